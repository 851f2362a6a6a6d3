// kitt-learn: the learner's offline command line (fit, generate, refine, info, evaluate) on
// demonstration CSVs and model JSON files. Every output file is written atomically, and only
// after every input was read and checked.

#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "kitt/core/check.hpp"
#include "kitt/learner/demonstration.hpp"
#include "kitt/learner/generation.hpp"
#include "kitt/learner/model_file.hpp"
#include "kitt/learner/refinement.hpp"

namespace {

using kitt::core::ConfigError;
using namespace kitt::learner;

GenerationMethod parseMethod(const std::string& name) {
  const auto m = methodFromName(name);
  if (!m) {
    std::string all;
    for (GenerationMethod g : allMethods()) all += std::string(all.empty() ? "" : ", ") + std::string(methodName(g));
    throw ConfigError("--method: '" + name + "' unknown, expected one of " + all);
  }
  return *m;
}

void printInfo(const PrimitiveModel& m, std::ostream& out) {
  const HmmModel& h = m.hmm;
  char line[256];
  out << "primitive " << m.name << " version " << m.version << " (" << m.origin << ")\n";
  std::snprintf(line, sizeof line,
                "states %d, mixtures %d, dimensions %d, log-likelihood %.6g, EM iterations %d\n",
                h.num_states, h.num_mixtures, h.dim, h.log_likelihood, h.iterations);
  out << line;
  std::snprintf(line, sizeof line, "duration %.4g s, sample period %.4g s, data scale %.4g\n",
                h.duration, h.sample_period, h.data_scale);
  out << line;
  out << "dimensions:";
  for (const auto& n : m.dim_names) out << " " << n;
  out << "\ngeneration method " << methodName(m.method)
      << (m.reference ? " (refined: stored reference)" : "") << "\n";
  out << "state  a_ii      duration[s]  occupancy  mean\n";
  for (int i = 0; i < h.num_states; ++i) {
    std::snprintf(line, sizeof line, "%5d  %.6f  %11.4f  %9.4f ", i, h.transitions(i, i),
                  h.state_durations(i), h.occupancy(i));
    out << line;
    const Vector& mu = h.components[static_cast<size_t>(h.component(i, 0))].mean;
    for (Eigen::Index d = 0; d < mu.size(); ++d) {
      std::snprintf(line, sizeof line, " %.6g", mu(d));
      out << line;
    }
    out << "\n";
  }
  out << "demonstrations:";
  for (const auto& d : m.demonstrations) out << " " << d;
  out << "\n";
}

std::vector<std::filesystem::path> toPaths(const std::vector<std::string>& v) {
  return {v.begin(), v.end()};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kitt-learn: fit, generate, refine and inspect HMM motion primitives offline"};
  app.require_subcommand(1);

  HmmConfig config;
  config.end_in_last_state = true;  // as kitt-learner: primitives end at rest at their target
  std::string out_path, model_path, name = "primitive", method_name(methodName(kDefaultGenerationMethod));
  std::vector<std::string> demo_files;
  auto* fit_cmd = app.add_subcommand("fit", "batch-fit a model from demonstration CSVs");
  fit_cmd->add_option("--states", config.num_states, "number of HMM states L")->capture_default_str();
  fit_cmd->add_option("--mixtures", config.num_mixtures, "Gaussians per state M")->capture_default_str();
  fit_cmd->add_option("--floor", config.covariance_floor,
                      "covariance floor relative to the data variance")->capture_default_str();
  fit_cmd->add_option("--name", name, "primitive name stored in the model")->capture_default_str();
  fit_cmd->add_option("--out", out_path, "model file to write (JSON)")->required();
  fit_cmd->add_option("demos", demo_files, "demonstration CSV files")->required();

  double dt = 0.01, duration = 0.0;
  bool with_velocity = false;
  auto* gen_cmd = app.add_subcommand("generate", "generate the reference trajectory of a model");
  gen_cmd->add_option("model", model_path, "model file")->required();
  gen_cmd->add_option("--out", out_path, "trajectory CSV to write")->required();
  gen_cmd->add_option("--dt", dt, "sample period, s")->capture_default_str();
  gen_cmd->add_option("--duration", duration, "duration, s (default: the demonstrations')");
  gen_cmd->add_option("--method", method_name, "paper, hard, soft, phase-fb, phase-gmr")
      ->capture_default_str();
  gen_cmd->add_flag("--velocity", with_velocity, "add velocity columns d<name>");

  double eta = 0.5, correction_start = -1.0;
  bool raw = false;
  std::string corrected_file;
  auto* refine_cmd = app.add_subcommand("refine", "refine a model with a corrected execution");
  refine_cmd->add_option("model", model_path, "model file")->required();
  refine_cmd->add_option("corrected", corrected_file, "corrected execution CSV")->required();
  refine_cmd->add_option("--eta", eta, "forgetting factor, 0..1")->capture_default_str();
  refine_cmd->add_option("--correction-start", correction_start,
                         "time (s) at which the correction began; the reference before it is kept "
                         "(default: found where the execution leaves the reference)");
  refine_cmd->add_flag("--raw", raw,
                       "no splice, no end anchor: the refined model's own generation is the "
                       "reference");
  refine_cmd->add_option("--out", out_path, "refined model file to write")->required();

  auto* info_cmd = app.add_subcommand("info", "print a model's states, likelihood, durations, means");
  info_cmd->add_option("model", model_path, "model file")->required();

  auto* eval_cmd = app.add_subcommand(
      "evaluate", "reproduction error of every generation method against demonstrations");
  eval_cmd->add_option("model", model_path, "model file")->required();
  eval_cmd->add_option("demos", demo_files, "demonstration CSV files")->required();

  CLI11_PARSE(app, argc, argv);

  try {
    if (fit_cmd->parsed()) {
      const std::vector<Demonstration> demos =
          readDemonstrationCsvs(toPaths(demo_files), config.num_states);
      std::vector<Sequence> seqs;
      for (const auto& d : demos) seqs.push_back(toSequence(d));
      PrimitiveModel m;
      m.name = name;
      m.dim_names = demos.front().dim_names;
      m.hmm = fit(config, seqs);
      for (const auto& d : demos) m.demonstrations.push_back(d.id);
      writeModelFile(out_path, m);
      std::printf("fit %zu demonstrations: %d states, log-likelihood %.6g after %d EM iterations -> %s\n",
                  demos.size(), m.hmm.num_states, m.hmm.log_likelihood, m.hmm.iterations,
                  out_path.c_str());
    } else if (gen_cmd->parsed()) {
      const PrimitiveModel m = readModelFile(model_path);
      GenerationRequest request;
      request.method = parseMethod(method_name);
      request.sample_period = dt;
      request.duration = duration;
      if (!(dt > 0.0)) throw ConfigError("--dt " + std::to_string(dt) + ", expected > 0");
      if (duration < 0.0) throw ConfigError("--duration must be >= 0");
      const Trajectory tr = m.trajectory(request);
      std::vector<std::string> names = m.dim_names;
      if (names.empty()) {
        for (int d = 0; d < m.hmm.dim; ++d) names.push_back("x" + std::to_string(d));
      }
      writeFileAtomically(out_path, formatTrajectoryCsv(tr.t, tr.position, names,
                                                        with_velocity ? &tr.velocity : nullptr));
      std::printf("generated %ld samples (%.4g s at %.4g s) -> %s\n",
                  static_cast<long>(tr.t.size()), tr.t(tr.t.size() - 1), tr.sample_period,
                  out_path.c_str());
    } else if (refine_cmd->parsed()) {
      const PrimitiveModel m = readModelFile(model_path);
      const Demonstration corrected = readDemonstrationCsv(corrected_file);
      if (corrected.dim_names != m.dim_names) {
        throw ConfigError(corrected_file + ":1: dimensions differ from the model " + model_path);
      }
      const std::string problem = validateDemonstration(corrected, m.hmm.num_states);
      if (!problem.empty()) throw ConfigError(corrected_file + ": " + problem);
      RefinementConfig rc;
      rc.eta = eta;
      rc.method = m.method;
      rc.raw = raw;
      const Trajectory* ref = m.reference ? &*m.reference : nullptr;
      const Sequence seq = toSequence(corrected);
      const bool detected = refine_cmd->count("--correction-start") == 0;
      if (detected) correction_start = detectCorrectionStart(m.hmm, seq, rc.method, ref);
      const RefinementResult r = refine(m.hmm, seq, correction_start, rc, ref);
      PrimitiveModel out = m;
      out.version = m.version + 1;
      out.origin = "refine";
      out.hmm = r.model;
      out.eta = eta;
      out.correction_start = correction_start;
      out.demonstrations.push_back(corrected.id);
      // Raw: the reference is the model's own generation, so none is stored.
      if (raw) {
        out.reference.reset();
      } else {
        out.reference = r.reference;
      }
      writeModelFile(out_path, out);
      char start[64] = "correction start not found";
      if (correction_start >= 0.0) {
        std::snprintf(start, sizeof start, "correction start %.3f s (%s)", correction_start,
                      detected ? "detected" : "given");
      }
      std::printf("refined %s v%d -> v%d with eta %.3g%s, %s: log-likelihood %.6g -> %s\n",
                  m.name.c_str(), m.version, out.version, eta, raw ? " (raw)" : "", start,
                  out.hmm.log_likelihood, out_path.c_str());
    } else if (info_cmd->parsed()) {
      printInfo(readModelFile(model_path), std::cout);
    } else if (eval_cmd->parsed()) {
      const PrimitiveModel m = readModelFile(model_path);
      const std::vector<Demonstration> demos =
          readDemonstrationCsvs(toPaths(demo_files), m.hmm.num_states);
      std::vector<Sequence> seqs;
      for (const auto& d : demos) {
        if (d.dim_names != m.dim_names) {
          throw ConfigError(d.source + ":1: dimensions differ from the model " + model_path);
        }
        seqs.push_back(toSequence(d));
      }
      std::printf("method      RMSE         max step     mean-demo max step  end error\n");
      for (GenerationMethod g : allMethods()) {
        GenerationRequest request;
        request.method = g;
        request.sample_period = m.hmm.sample_period;
        const ReproductionError e = measureReproduction(generate(m.hmm, request), seqs);
        std::printf("%-10s  %.6g  %.6g  %.6g  %.6g\n", std::string(methodName(g)).c_str(),
                    e.rmse, e.max_step, e.mean_demo_max_step, e.end_error);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kitt-learn: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
