#include "kitt/learner/model_file.hpp"

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "kitt/core/check.hpp"
#include "kitt/learner/refinement.hpp"

namespace kitt::learner {
namespace {

using core::ConfigError;
using nlohmann::json;

constexpr const char* kDemoFormat = "kitt-learner-demonstration";
constexpr int kDemoFormatVersion = 1;

json toJson(const Vector& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    // nlohmann writes non-finite numbers as null; keep that explicit.
    a.push_back(std::isfinite(v(i)) ? json(v(i)) : json(nullptr));
  }
  return a;
}

json toJson(const Matrix& m) {
  json a = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) a.push_back(toJson(Vector(m.row(r).transpose())));
  return a;
}

// Field access with messages naming the path.
const json& field(const json& j, const char* name, const std::string& where) {
  if (!j.is_object() || !j.contains(name)) {
    throw ConfigError(where + ": missing field '" + name + "'");
  }
  return j.at(name);
}

double number(const json& j, const std::string& where) {
  if (!j.is_number()) throw ConfigError(where + ": expected a number");
  return j.get<double>();
}

int integer(const json& j, const std::string& where) {
  if (!j.is_number_integer()) throw ConfigError(where + ": expected an integer");
  return j.get<int>();
}

std::string text(const json& j, const std::string& where) {
  if (!j.is_string()) throw ConfigError(where + ": expected a string");
  return j.get<std::string>();
}

Vector vec(const json& j, const std::string& where, Eigen::Index size, bool allow_null = false) {
  if (!j.is_array() || (size >= 0 && static_cast<Eigen::Index>(j.size()) != size)) {
    throw ConfigError(where + ": expected an array of " + std::to_string(size) + " numbers");
  }
  Vector v(static_cast<Eigen::Index>(j.size()));
  for (size_t i = 0; i < j.size(); ++i) {
    if (allow_null && j[i].is_null()) {
      v(static_cast<Eigen::Index>(i)) = std::nan("");
      continue;
    }
    v(static_cast<Eigen::Index>(i)) = number(j[i], where + "[" + std::to_string(i) + "]");
  }
  return v;
}

Matrix mat(const json& j, const std::string& where, Eigen::Index rows, Eigen::Index cols,
           bool allow_null = false) {
  if (!j.is_array() || (rows >= 0 && static_cast<Eigen::Index>(j.size()) != rows)) {
    throw ConfigError(where + ": expected " + std::to_string(rows) + " rows");
  }
  Matrix m(static_cast<Eigen::Index>(j.size()), cols);
  for (size_t r = 0; r < j.size(); ++r) {
    m.row(static_cast<Eigen::Index>(r)) =
        vec(j[r], where + "[" + std::to_string(r) + "]", cols, allow_null).transpose();
  }
  return m;
}

json timeSpaceJson(const TimeSpaceGaussian& g) {
  return json{{"time_mean", g.time_mean},
              {"time_variance", g.time_variance},
              {"mean", toJson(g.mean)},
              {"time_covariance", toJson(g.time_covariance)},
              {"covariance", toJson(g.covariance)}};
}

TimeSpaceGaussian timeSpaceFrom(const json& j, const std::string& where, int D) {
  TimeSpaceGaussian g;
  g.time_mean = number(field(j, "time_mean", where), where + ".time_mean");
  g.time_variance = number(field(j, "time_variance", where), where + ".time_variance");
  g.mean = vec(field(j, "mean", where), where + ".mean", D);
  g.time_covariance = vec(field(j, "time_covariance", where), where + ".time_covariance", D);
  g.covariance = mat(field(j, "covariance", where), where + ".covariance", D, D);
  return g;
}

std::string checksumOf(const json& model) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "fnv1a64:%016" PRIx64, fnv1a64(model.dump()));
  return buf;
}

json wrap(const char* format, int version, json body) {
  json file;
  file["format"] = format;
  file["format_version"] = version;
  file["checksum"] = checksumOf(body);
  file["model"] = std::move(body);
  return file;
}

const json& unwrap(const json& file, const char* format, int version, const std::string& where) {
  if (!file.is_object()) throw ConfigError(where + ": not a JSON object");
  const std::string f = text(field(file, "format", where), where + ": format");
  if (f != format) throw ConfigError(where + ": format '" + f + "', expected '" + format + "'");
  const int v = integer(field(file, "format_version", where), where + ": format_version");
  if (v != version) {
    throw ConfigError(where + ": format_version " + std::to_string(v) + ", this build reads " +
                      std::to_string(version));
  }
  const json& body = field(file, "model", where);
  const std::string sum = text(field(file, "checksum", where), where + ": checksum");
  if (sum != checksumOf(body)) {
    throw ConfigError(where + ": checksum mismatch (file says " + sum + ", content has " +
                      checksumOf(body) + "): the file is corrupted");
  }
  return body;
}

}  // namespace

Trajectory PrimitiveModel::trajectory(const GenerationRequest& request) const {
  return referenceTrajectory(hmm, reference ? &*reference : nullptr, request);
}

uint64_t fnv1a64(const std::string& bytes) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (const char c : bytes) {
    h ^= static_cast<uint8_t>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}

std::string formatModelJson(const PrimitiveModel& model) {
  const HmmModel& h = model.hmm;
  json hmm;
  hmm["num_states"] = h.num_states;
  hmm["num_mixtures"] = h.num_mixtures;
  hmm["dim"] = h.dim;
  hmm["priors"] = toJson(h.priors);
  hmm["transitions"] = toJson(h.transitions);
  hmm["mixture_weights"] = toJson(h.mixture_weights);
  json comps = json::array();
  for (const Gaussian& g : h.components) {
    comps.push_back(json{{"mean", toJson(g.mean)}, {"covariance", toJson(g.covariance)}});
  }
  hmm["components"] = comps;
  json local = json::array(), phase = json::array();
  for (const auto& g : h.local) local.push_back(timeSpaceJson(g));
  for (const auto& g : h.phase) phase.push_back(timeSpaceJson(g));
  hmm["local"] = local;
  hmm["phase"] = phase;
  hmm["occupancy"] = toJson(h.occupancy);
  hmm["state_durations"] = toJson(h.state_durations);
  hmm["duration"] = h.duration;
  hmm["sample_period"] = h.sample_period;
  hmm["data_scale"] = h.data_scale;
  if (h.end_mean.size() > 0) hmm["end_mean"] = toJson(h.end_mean);
  hmm["log_likelihood"] = h.log_likelihood;
  hmm["iterations"] = h.iterations;
  json body;
  body["name"] = model.name;
  body["version"] = model.version;
  body["dim_names"] = model.dim_names;
  body["point_in_link"] = model.point_in_link;
  body["origin"] = model.origin;
  body["demonstrations"] = model.demonstrations;
  body["eta"] = model.eta;
  body["correction_start"] = model.correction_start;
  body["last_sequence"] = model.last_sequence;
  body["utime"] = model.utime;
  body["generation_method"] = std::string(methodName(model.method));
  body["hmm"] = hmm;
  if (model.reference) {
    body["reference"] = json{{"t", toJson(model.reference->t)},
                             {"position", toJson(Matrix(model.reference->position.transpose()))}};
  } else {
    body["reference"] = nullptr;
  }
  return wrap(kModelFormat, kModelFormatVersion, body).dump(1) + "\n";
}

PrimitiveModel parseModelJson(const std::string& contents, const std::string& file) {
  json doc;
  try {
    doc = json::parse(contents);
  } catch (const json::exception& e) {
    // parse_error, and out_of_range for a number that overflows a double (1e999).
    throw ConfigError(file + ": not valid JSON (" + e.what() + ")");
  }
  const json& body = unwrap(doc, kModelFormat, kModelFormatVersion, file);
  PrimitiveModel m;
  const std::string w = file;
  m.name = text(field(body, "name", w), w + ": name");
  m.version = integer(field(body, "version", w), w + ": version");
  const json& names = field(body, "dim_names", w);
  if (!names.is_array()) throw ConfigError(w + ": dim_names: expected an array");
  for (const auto& n : names) m.dim_names.push_back(text(n, w + ": dim_names"));
  const Vector pil = vec(field(body, "point_in_link", w), w + ": point_in_link", 3);
  for (int i = 0; i < 3; ++i) m.point_in_link[static_cast<size_t>(i)] = pil(i);
  m.origin = text(field(body, "origin", w), w + ": origin");
  const json& demos = field(body, "demonstrations", w);
  if (!demos.is_array()) throw ConfigError(w + ": demonstrations: expected an array");
  for (const auto& d : demos) m.demonstrations.push_back(text(d, w + ": demonstrations"));
  m.eta = number(field(body, "eta", w), w + ": eta");
  m.correction_start = number(field(body, "correction_start", w), w + ": correction_start");
  const json& seq = field(body, "last_sequence", w);
  if (!seq.is_number_unsigned() && !seq.is_number_integer()) {
    throw ConfigError(w + ": last_sequence: expected an integer");
  }
  m.last_sequence = seq.get<uint64_t>();
  // Optional: model files written before the robot clock was recorded have none (0: unknown).
  if (body.contains("utime")) {
    const json& ut = body["utime"];
    if (!ut.is_number_integer() || ut.get<int64_t>() < 0) {
      throw ConfigError(w + ": utime: expected an integer >= 0 (µs), got " + ut.dump());
    }
    m.utime = ut.get<int64_t>();
  }
  const std::string method = text(field(body, "generation_method", w), w + ": generation_method");
  const auto parsed = methodFromName(method);
  if (!parsed) throw ConfigError(w + ": generation_method '" + method + "' unknown");
  m.method = *parsed;

  const json& hj = field(body, "hmm", w);
  const std::string hw = w + ": hmm";
  HmmModel& h = m.hmm;
  h.num_states = integer(field(hj, "num_states", hw), hw + ".num_states");
  h.num_mixtures = integer(field(hj, "num_mixtures", hw), hw + ".num_mixtures");
  h.dim = integer(field(hj, "dim", hw), hw + ".dim");
  if (h.num_states < 1 || h.num_states > 1000 || h.num_mixtures < 1 || h.num_mixtures > 64 ||
      h.dim < 1 || h.dim > 1000) {
    throw ConfigError(hw + ": num_states/num_mixtures/dim out of range");
  }
  const int L = h.num_states, M = h.num_mixtures, D = h.dim;
  h.priors = vec(field(hj, "priors", hw), hw + ".priors", L);
  h.transitions = mat(field(hj, "transitions", hw), hw + ".transitions", L, L);
  h.mixture_weights = mat(field(hj, "mixture_weights", hw), hw + ".mixture_weights", L, M);
  const json& comps = field(hj, "components", hw);
  if (!comps.is_array() || comps.size() != static_cast<size_t>(L * M)) {
    throw ConfigError(hw + ".components: expected " + std::to_string(L * M) + " entries");
  }
  for (size_t c = 0; c < comps.size(); ++c) {
    const std::string cw = hw + ".components[" + std::to_string(c) + "]";
    h.components.push_back(Gaussian{vec(field(comps[c], "mean", cw), cw + ".mean", D),
                                    mat(field(comps[c], "covariance", cw), cw + ".covariance",
                                        D, D)});
  }
  for (const char* key : {"local", "phase"}) {
    const json& arr = field(hj, key, hw);
    if (!arr.is_array() || arr.size() != static_cast<size_t>(L)) {
      throw ConfigError(hw + "." + key + ": expected " + std::to_string(L) + " entries");
    }
    auto& out = std::string(key) == "local" ? h.local : h.phase;
    for (size_t i = 0; i < arr.size(); ++i) {
      out.push_back(timeSpaceFrom(arr[i], hw + "." + key + "[" + std::to_string(i) + "]", D));
    }
  }
  h.occupancy = vec(field(hj, "occupancy", hw), hw + ".occupancy", L);
  h.state_durations = vec(field(hj, "state_durations", hw), hw + ".state_durations", L);
  h.duration = number(field(hj, "duration", hw), hw + ".duration");
  h.sample_period = number(field(hj, "sample_period", hw), hw + ".sample_period");
  h.data_scale = number(field(hj, "data_scale", hw), hw + ".data_scale");
  // Optional (models written before it existed have none).
  if (hj.contains("end_mean")) h.end_mean = vec(hj["end_mean"], hw + ".end_mean", D);
  h.log_likelihood = number(field(hj, "log_likelihood", hw), hw + ".log_likelihood");
  h.iterations = integer(field(hj, "iterations", hw), hw + ".iterations");
  const std::string problem = checkModel(h);
  if (!problem.empty()) throw ConfigError(hw + ": " + problem);
  const json& ref = field(body, "reference", w);
  if (!ref.is_null()) {
    Trajectory tr;
    tr.t = vec(field(ref, "t", w + ": reference"), w + ": reference.t", -1);
    if (tr.t.size() < 2) throw ConfigError(w + ": reference.t: fewer than 2 samples");
    for (Eigen::Index k = 1; k < tr.t.size(); ++k) {
      if (!(tr.t(k) > tr.t(k - 1))) throw ConfigError(w + ": reference.t: not increasing");
    }
    tr.position = mat(field(ref, "position", w + ": reference"), w + ": reference.position",
                      tr.t.size(), D)
                      .transpose();
    tr.sample_period = (tr.t(tr.t.size() - 1) - tr.t(0)) / static_cast<double>(tr.t.size() - 1);
    m.reference = std::move(tr);
  }
  if (!m.dim_names.empty() && static_cast<int>(m.dim_names.size()) != D) {
    throw ConfigError(w + ": " + std::to_string(m.dim_names.size()) + " dim_names for dim " +
                      std::to_string(D));
  }
  return m;
}

PrimitiveModel readModelFile(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw ConfigError(path.string() + ": no such file");
  return parseModelJson(readFile(path), path.string());
}

void writeModelFile(const std::filesystem::path& path, const PrimitiveModel& model,
                    const std::function<void()>& before_rename) {
  writeFileAtomically(path, formatModelJson(model), before_rename);
}

std::string formatDemonstrationJson(const Demonstration& demo, uint64_t sequence,
                                    const std::string& reason) {
  json body;
  body["id"] = demo.id;
  body["primitive"] = demo.primitive;
  body["kind"] = demo.kind == DemonstrationKind::kBatch ? "batch" : "refinement";
  body["base_version"] = demo.base_version;
  body["source"] = demo.source;
  body["point_in_link"] = toJson(Vector(Eigen::Map<const Eigen::Vector3d>(demo.point_in_link.data())));
  body["correction_start"] = std::isfinite(demo.correction_start) ? json(demo.correction_start)
                                                                  : json(nullptr);
  body["sample_period"] = std::isfinite(demo.sample_period) ? json(demo.sample_period)
                                                            : json(nullptr);
  body["dim_names"] = demo.dim_names;
  body["t"] = toJson(demo.t);
  body["position"] = toJson(Matrix(demo.position.transpose()));
  body["sequence"] = sequence;
  if (!reason.empty()) body["rejected_because"] = reason;
  return wrap(kDemoFormat, kDemoFormatVersion, body).dump() + "\n";
}

Demonstration parseDemonstrationJson(const std::string& contents, const std::string& file,
                                     uint64_t* sequence) {
  json doc;
  try {
    doc = json::parse(contents);
  } catch (const json::exception& e) {
    // parse_error, and out_of_range for a number that overflows a double (1e999).
    throw ConfigError(file + ": not valid JSON (" + e.what() + ")");
  }
  const json& b = unwrap(doc, kDemoFormat, kDemoFormatVersion, file);
  Demonstration d;
  const std::string& w = file;
  d.id = text(field(b, "id", w), w + ": id");
  d.primitive = text(field(b, "primitive", w), w + ": primitive");
  const std::string kind = text(field(b, "kind", w), w + ": kind");
  if (kind != "batch" && kind != "refinement") throw ConfigError(w + ": kind '" + kind + "'");
  d.kind = kind == "batch" ? DemonstrationKind::kBatch : DemonstrationKind::kRefinement;
  d.base_version = integer(field(b, "base_version", w), w + ": base_version");
  d.source = text(field(b, "source", w), w + ": source");
  const Vector pil = vec(field(b, "point_in_link", w), w + ": point_in_link", 3);
  for (int i = 0; i < 3; ++i) d.point_in_link[static_cast<size_t>(i)] = pil(i);
  d.correction_start = number(field(b, "correction_start", w), w + ": correction_start");
  d.sample_period = number(field(b, "sample_period", w), w + ": sample_period");
  const json& names = field(b, "dim_names", w);
  if (!names.is_array()) throw ConfigError(w + ": dim_names: expected an array");
  for (const auto& n : names) d.dim_names.push_back(text(n, w + ": dim_names"));
  d.t = vec(field(b, "t", w), w + ": t", -1);
  const auto D = static_cast<Eigen::Index>(d.dim_names.size());
  d.position = mat(field(b, "position", w), w + ": position", d.t.size(), D).transpose();
  if (sequence != nullptr) {
    const json& s = field(b, "sequence", w);
    if (!s.is_number_unsigned() && !s.is_number_integer()) {
      throw ConfigError(w + ": sequence: expected an integer");
    }
    *sequence = s.get<uint64_t>();
  }
  return d;
}

}  // namespace kitt::learner
