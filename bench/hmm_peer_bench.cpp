// Peer benchmark: Baum-Welch of kitt::learner against GHMM (libghmm-dev, 0.9~rc3 in Debian
// bookworm) on the same data, from the same initial model, for the same number of iterations.
//
// Data: the learner benchmark's seeded demonstrations, test::pickPlaceDemos(5, 7, 1000)
// (5 x 1000 samples x 3-D), in millimetres (see the floor below). Model: left-to-right, L = 7
// states, one Gaussian per state with a full 3x3 covariance (GHMM: GHMM_kContinuousHMM |
// GHMM_kMultivariate, density 'multinormal'; GHMM expresses the same model). Initial model:
// kitt's k-bins initialisation, copied into GHMM's structures.
//
// Where GHMM's Baum-Welch differs, and what the benchmark does about it:
// - Covariance M-step: GHMM accumulates gamma (o - mu_old)(o - mu_old)^T with the mean of the
//   E-step model, so its covariance is the maximiser's plus (mu_new - mu_old)(mu_new - mu_old)^T.
//   The setup checks exactly that after one iteration (1e-9 relative). The two runs therefore
//   take slightly different paths and agree only as the means settle: the log-likelihoods after
//   kIterations are asserted to agree to kLogLikelihoodTolerance (relative).
// - Covariance floor: GHMM clamps every covariance entry with |u| <= 1e-4 to +-1e-4 (also
//   off-diagonal ones); kitt clips eigenvalues. In millimetres neither binds here (kitt's EM floor
//   is set to 1e-12 mm^2; the setup checks that no GHMM entry sits at +-1e-4).
// - Stopping: GHMM stops when the gain is below max(1e-4, eps) * |log p| and cannot be told
//   otherwise; so each GHMM iteration is one call of ghmm_cmodel_baum_welch with max_iter = 1
//   (one E-step and one M-step), kIterations times. kitt runs with min = max = kIterations.
// - The log-likelihood returned: GHMM's is of the model before its last M-step, so the final
//   model's is computed by ghmm_cmodel_likelihood (forward pass, timed); kitt's baumWelch ends
//   with an E-step on the final model (timed).
// - GHMM's message log (message.txt in the working directory, opened per message) is switched
//   off, so its time is Baum-Welch only.

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

extern "C" {
#include <ghmm/ghmm.h>
#include <ghmm/smodel.h>
#include <ghmm/sreestimate.h>
// Exported by libghmm but not in its installed headers (matrixop.h, mes.h).
int ighmm_invert_det(double* sigmainv, double* det, int length, double* cov);
void ighmm_mes_init(char* logfile, void (*winfct)(const char*), int argc, char* argv[]);
int ighmm_mes_ability(int on);
}

#include "kitt/learner/hmm.hpp"
#include "synthetic.hpp"

namespace {

using namespace kitt::learner;

constexpr int kIterations = 30;
constexpr double kLogLikelihoodTolerance = 1e-6;  // relative, after kIterations
constexpr double kFirstStepTolerance = 1e-9;      // relative, initial model and first M-step
constexpr double kMillimetre = 1000.0;            // data unit: mm

[[noreturn]] void fail(const std::string& what) {
  std::fprintf(stderr, "bench_hmm_peer: %s\n", what.c_str());
  std::abort();
}

const std::vector<Sequence>& demos() {
  static const std::vector<Sequence> d = [] {
    std::vector<Sequence> s = test::pickPlaceDemos(5, 7, 1000);
    for (auto& q : s) q.x *= kMillimetre;
    return s;
  }();
  return d;
}

HmmConfig config(int iterations) {
  HmmConfig c;
  c.num_states = 7;
  c.num_mixtures = 1;
  c.max_iterations = iterations;
  c.min_iterations = iterations;
  c.tolerance = 0.0;
  return c;
}

BaumWelchOptions options() {
  BaumWelchOptions o;
  o.floor = 1e-12;  // mm^2: no floor in effect
  return o;
}

const HmmModel& initial() {
  static const HmmModel m = initKbins(config(kIterations), demos());
  return m;
}

// GHMM's model and sequences, owned.
struct GhmmModel {
  ghmm_cmodel* smo = nullptr;
  explicit GhmmModel(ghmm_cmodel* m) : smo(m) {}
  GhmmModel(const GhmmModel&) = delete;
  GhmmModel& operator=(const GhmmModel&) = delete;
  ~GhmmModel() {
    if (smo != nullptr) ghmm_cmodel_free(&smo);
  }
};

struct GhmmSequences {
  ghmm_cseq* sqd = nullptr;
  GhmmSequences() = default;
  GhmmSequences(const GhmmSequences&) = delete;
  GhmmSequences& operator=(const GhmmSequences&) = delete;
  ~GhmmSequences() {
    if (sqd != nullptr) ghmm_cseq_free(&sqd);
  }
};

void setEmission(ghmm_c_emission& e, const Gaussian& g) {
  const int D = static_cast<int>(g.mean.size());
  for (int a = 0; a < D; ++a) {
    e.mean.vec[a] = g.mean(a);
    for (int b = 0; b < D; ++b) e.variance.mat[a * D + b] = g.covariance(a, b);
  }
  ighmm_invert_det(e.sigmainv, &e.det, D, e.variance.mat);
}

// kitt's left-to-right model as a GHMM continuous multivariate model (M = 1).
ghmm_cmodel* toGhmm(const HmmModel& m) {
  const int L = m.num_states, D = m.dim;
  if (m.num_mixtures != 1) fail("toGhmm: only M = 1");
  ghmm_cmodel* smo = ghmm_cmodel_calloc(L, GHMM_kContinuousHMM | GHMM_kMultivariate);
  if (smo == nullptr) fail("ghmm_cmodel_calloc failed");
  smo->M = 1;
  smo->dim = D;
  smo->cos = 1;
  smo->prior = -1;
  for (int i = 0; i < L; ++i) {
    ghmm_cstate& s = smo->s[i];
    const int in = i > 0 ? 2 : 1, out = i + 1 < L ? 2 : 1;
    if (ghmm_cstate_alloc(&s, 1, in, out, 1) != 0) fail("ghmm_cstate_alloc failed");
    s.M = 1;
    s.pi = m.priors(i);
    s.fix = 0;
    s.c[0] = 1.0;
    s.out_states = out;
    s.in_states = in;
    s.out_id[0] = i;
    s.out_a[0][0] = m.transitions(i, i);
    if (out == 2) {
      s.out_id[1] = i + 1;
      s.out_a[0][1] = m.transitions(i, i + 1);
    }
    if (in == 2) {
      s.in_id[0] = i - 1;
      s.in_a[0][0] = m.transitions(i - 1, i);
    }
    s.in_id[in - 1] = i;
    s.in_a[0][in - 1] = m.transitions(i, i);
    ghmm_c_emission& e = s.e[0];
    e.type = multinormal;
    e.dimension = D;
    e.fixed = 0;
    if (ghmm_c_emission_alloc(&e, D) != 0) fail("ghmm_c_emission_alloc failed");
    setEmission(e, m.components[static_cast<size_t>(i)]);
  }
  if (ghmm_cmodel_check(smo) != 0) fail("ghmm_cmodel_check rejects the converted model");
  return smo;
}

void toGhmm(const std::vector<Sequence>& seqs, GhmmSequences& out) {
  out.sqd = ghmm_cseq_calloc(static_cast<long>(seqs.size()));
  if (out.sqd == nullptr) fail("ghmm_cseq_calloc failed");
  const int D = static_cast<int>(seqs.front().x.rows());
  out.sqd->dim = D;
  out.sqd->total_w = 0.0;
  for (size_t k = 0; k < seqs.size(); ++k) {
    const auto T = seqs[k].x.cols();
    auto* data = static_cast<double*>(std::malloc(sizeof(double) * static_cast<size_t>(T * D)));
    for (Eigen::Index t = 0; t < T; ++t) {
      for (int d = 0; d < D; ++d) data[t * D + d] = seqs[k].x(d, t);
    }
    out.sqd->seq[k] = data;
    out.sqd->seq_len[k] = static_cast<int>(T * D);  // GHMM counts doubles, not samples
    out.sqd->seq_w[k] = seqs[k].weight;
    out.sqd->total_w += seqs[k].weight;
  }
}

const GhmmSequences& ghmmDemos() {
  static GhmmSequences s;
  if (s.sqd == nullptr) toGhmm(demos(), s);
  return s;
}

double ghmmLogLikelihood(ghmm_cmodel* smo) {
  double ll = 0.0;
  if (ghmm_cmodel_likelihood(smo, ghmmDemos().sqd, &ll) < 0) fail("ghmm_cmodel_likelihood failed");
  return ll;
}

// kIterations of GHMM's Baum-Welch on smo (in place), one E+M step per call.
void ghmmBaumWelch(ghmm_cmodel* smo, int iterations) {
  double logp = 0.0;
  ghmm_cmodel_baum_welch_context cs{smo, ghmmDemos().sqd, &logp, 0.0, 1};
  for (int n = 0; n < iterations; ++n) {
    if (ghmm_cmodel_baum_welch(&cs) != 0) fail("ghmm_cmodel_baum_welch failed");
  }
}

double relative(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

// The checks that make the times comparable; abort with the numbers if any fails.
void checkAgreement() {
  const HmmModel& init = initial();
  HmmData data;
  double kitt_ll0 = 0.0;
  for (const auto& s : demos()) kitt_ll0 += s.weight * logLikelihood(init, data, s.x);
  GhmmModel g(toGhmm(init));
  const double ghmm_ll0 = ghmmLogLikelihood(g.smo);
  if (!(relative(ghmm_ll0, kitt_ll0) <= kFirstStepTolerance)) {
    fail("initial model: log-likelihoods disagree: kitt " + std::to_string(kitt_ll0) + ", GHMM " +
         std::to_string(ghmm_ll0));
  }

  // One iteration: same means; GHMM's covariance = kitt's + d d^T, d = mu_new - mu_old.
  const HmmModel one = baumWelch(config(1), init, demos(), data, options());
  ghmmBaumWelch(g.smo, 1);
  const int L = init.num_states, D = init.dim;
  double worst_mean = 0.0, worst_cov = 0.0;
  for (int i = 0; i < L; ++i) {
    const Gaussian& k = one.components[static_cast<size_t>(i)];
    const ghmm_c_emission& e = g.smo->s[i].e[0];
    const Vector mu = Eigen::Map<const Vector>(e.mean.vec, D);
    Matrix cov(D, D);
    for (int a = 0; a < D; ++a) {
      for (int b = 0; b < D; ++b) cov(a, b) = e.variance.mat[a * D + b];
    }
    const Vector d = k.mean - init.components[static_cast<size_t>(i)].mean;
    worst_mean = std::max(worst_mean, (mu - k.mean).norm() / k.mean.norm());
    worst_cov = std::max(worst_cov, (cov - (k.covariance + d * d.transpose())).norm() /
                                        k.covariance.norm());
    const double a_kitt = one.transitions(i, i), a_ghmm = g.smo->s[i].out_a[0][0];
    if (!(std::abs(a_kitt - a_ghmm) <= kFirstStepTolerance)) {
      fail("first M-step: a_" + std::to_string(i) + std::to_string(i) + " kitt " +
           std::to_string(a_kitt) + ", GHMM " + std::to_string(a_ghmm));
    }
  }
  if (!(worst_mean <= kFirstStepTolerance) || !(worst_cov <= kFirstStepTolerance)) {
    fail("first M-step: means differ by " + std::to_string(worst_mean) +
         " (relative), covariances by " + std::to_string(worst_cov) +
         " after removing GHMM's (mu_new - mu_old)(mu_new - mu_old)^T term");
  }

  // kIterations: log-likelihoods of the final models.
  const HmmModel k = baumWelch(config(kIterations), init, demos(), data, options());
  if (k.iterations != kIterations) {
    fail("kitt stopped after " + std::to_string(k.iterations) + " iterations, not " +
         std::to_string(kIterations));
  }
  GhmmModel gn(toGhmm(init));
  ghmmBaumWelch(gn.smo, kIterations);
  const double ghmm_ll = ghmmLogLikelihood(gn.smo);
  int floored = 0;
  for (int i = 0; i < L; ++i) {
    for (int a = 0; a < D * D; ++a) {
      if (std::abs(gn.smo->s[i].e[0].variance.mat[a]) == GHMM_EPS_U) ++floored;
    }
  }
  if (floored > 0) fail(std::to_string(floored) + " GHMM covariance entries sit at its floor");
  const double rel = relative(ghmm_ll, k.log_likelihood);
  std::fprintf(stderr,
               "bench_hmm_peer: initial log-likelihood kitt %.6f, GHMM %.6f (rel. %.1e); first "
               "M-step: means %.1e, covariances %.1e (rel.); after %d iterations: kitt %.6f, "
               "GHMM %.6f (rel. %.2e, tolerance %.0e)\n",
               kitt_ll0, ghmm_ll0, relative(ghmm_ll0, kitt_ll0), worst_mean, worst_cov,
               kIterations, k.log_likelihood, ghmm_ll, rel, kLogLikelihoodTolerance);
  if (!(rel <= kLogLikelihoodTolerance)) {
    fail("log-likelihoods after " + std::to_string(kIterations) + " iterations disagree: kitt " +
         std::to_string(k.log_likelihood) + ", GHMM " + std::to_string(ghmm_ll));
  }
}

void BM_Kitt_BaumWelch(benchmark::State& state) {
  HmmData data;
  double ll = 0.0;
  for (auto _ : state) {
    const HmmModel m = baumWelch(config(kIterations), initial(), demos(), data, options());
    // (DoNotOptimize on a double breaks its value with GCC 12 + benchmark 1.7: use memory.)
    ll = m.log_likelihood;
    benchmark::ClobberMemory();
  }
  state.counters["iterations"] = kIterations;
  state.counters["log_likelihood"] = ll;
}
BENCHMARK(BM_Kitt_BaumWelch)->Unit(benchmark::kMillisecond)->Repetitions(5)
    ->ReportAggregatesOnly(true);

void BM_Ghmm_BaumWelch(benchmark::State& state) {
  double ll = 0.0;
  for (auto _ : state) {
    // A fresh conversion of the initial model each time (a few microseconds):
    // ghmm_cmodel_copy does not deep-copy multivariate emissions (it shares sigmainv and copies
    // D of the D x D covariance entries) and drops model_type.
    GhmmModel m(toGhmm(initial()));
    ghmmBaumWelch(m.smo, kIterations);
    ll = ghmmLogLikelihood(m.smo);
    benchmark::ClobberMemory();
  }
  state.counters["iterations"] = kIterations;
  state.counters["log_likelihood"] = ll;
}
BENCHMARK(BM_Ghmm_BaumWelch)->Unit(benchmark::kMillisecond)->Repetitions(5)
    ->ReportAggregatesOnly(true);

}  // namespace

int main(int argc, char** argv) {
  ighmm_mes_init(nullptr, nullptr, 0, nullptr);
  ighmm_mes_ability(0);
  checkAgreement();
  // The repetitions of the two run interleaved in random order unless the caller says otherwise:
  // on a shared machine load phases last seconds, and in back-to-back blocks of repetitions the
  // two would be timed under different load (the ratio is the figure of interest).
  std::vector<char*> args(argv, argv + argc);
  std::string interleave = "--benchmark_enable_random_interleaving=true";
  bool given = false;
  for (int i = 1; i < argc; ++i) {
    if (std::string_view(argv[i]).starts_with("--benchmark_enable_random_interleaving")) given = true;
  }
  if (!given) args.insert(args.begin() + 1, interleave.data());
  int count = static_cast<int>(args.size());
  args.push_back(nullptr);
  argc = count;
  argv = args.data();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
