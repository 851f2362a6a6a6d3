// Peer benchmark: one damped least-squares velocity IK step of the LWR 4+ end effector (6-D
// twist -> 7 joint velocities) by kitt-controller's StackSolver against Orocos KDL's
// ChainIkSolverVel_wdls on the same chain, in the same run.
//
// Both sides do the whole step from a configuration: kitt = forwardKinematics + tipJacobian +
// StackSolver::addLevel (the controller's [Tee] level); KDL = CartToJnt (its Jacobian solver +
// Householder SVD + damped inverse).
//
// Why wdls: kitt's inverse is A^T U diag(1 / max(sigma_i^2, eps^2)) U^T, i.e. exact for
// sigma_i >= eps and the gain sigma_i / eps^2 below. KDL's wdls inverts directions with
// sigma_i >= eps exactly too, and damps those below eps with
// lambda_s^2 = (1 - sigma_min^2 / eps^2) lambda^2; with lambda = eps the smallest direction gets
// sigma_min / eps^2, kitt's gain. So the two laws are the same whenever at most one singular value
// is below eps, and differ (by design) only when two or more are. ChainIkSolverVel_pinv and
// _pinv_givens truncate instead (1/sigma_i -> 0 below eps): a discontinuous law, not damping.
//
// The setup checks agreement first (abort on disagreement): on 64 seeded random configurations
// (no direction damped) and on near-singular ones (stretched elbow or aligned wrist axes, exactly
// one direction damped), |q_dot_kitt - q_dot_kdl|_inf <= 1e-9 rad/s for twists of 0.1 m/s and
// 0.3 rad/s.

#include <benchmark/benchmark.h>

#include <Eigen/SVD>
#include <kdl/chainiksolvervel_wdls.hpp>
#include <kdl/frames.hpp>
#include <kdl/jntarray.hpp>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "kdl_peer.hpp"
#include "kitt/controller/prioritized_ik.hpp"
#include "kitt/core/kinematics.hpp"
#include "lwr_fixture.hpp"

namespace kitt::bench {
namespace {

using controller::StackSolver;
using controller::TaskJacobian;
using controller::TaskVector;

// The controller's ik_eps (robots/controller.yaml), used as KDL's eps and lambda.
constexpr double kEps = 0.02;
constexpr double kTolerance = 1e-9;  // rad/s

struct Case {
  Eigen::VectorXd q;
  TaskVector xdot;
  KDL::JntArray q_kdl;
  KDL::Twist xdot_kdl;
};

std::vector<Case> makeCases(const std::vector<Eigen::VectorXd>& qs, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Case> cases;
  for (const auto& q : qs) {
    Case c;
    c.q = q;
    Eigen::Vector3d v(u(rng), u(rng), u(rng)), w(u(rng), u(rng), u(rng));
    v *= 0.1 / v.norm();
    w *= 0.3 / w.norm();
    c.xdot.resize(6);
    c.xdot << v, w;
    c.q_kdl = KDL::JntArray(static_cast<unsigned>(q.size()));
    c.q_kdl.data = q;
    c.xdot_kdl = KDL::Twist(KDL::Vector(v.x(), v.y(), v.z()), KDL::Vector(w.x(), w.y(), w.z()));
    cases.push_back(c);
  }
  return cases;
}

// Configurations near the LWR's singularities: the elbow almost stretched (q4 -> 0) or the
// wrist axes 5 and 7 almost aligned (q6 -> 0), from random configurations.
std::vector<Eigen::VectorXd> nearSingular(const core::KinematicModel& model, int count) {
  std::vector<Eigen::VectorXd> qs = randomConfigurations(model, count);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> small(0.0005, 0.01);
  for (size_t i = 0; i < qs.size(); ++i) qs[i](i % 2 == 0 ? 3 : 5) = small(rng);
  return qs;
}

int dampedDirections(const core::Jacobian6& J) {
  const Eigen::MatrixXd A = J;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A);
  int n = 0;
  for (Eigen::Index i = 0; i < svd.singularValues().size(); ++i) {
    if (svd.singularValues()(i) < kEps) ++n;
  }
  return n;
}

const core::KinematicModel& model() {
  static const core::KinematicModel m = lwrModel();
  return m;
}
const KDL::Chain& chain() {
  static const KDL::Chain c = toKdlChain(model());
  return c;
}

// kitt's step: FK, tip Jacobian, one [Tee] level.
void kittStep(core::KinematicData& data, core::Jacobian6& J6, TaskJacobian& J, StackSolver& s,
              const Case& c) {
  core::forwardKinematics(model(), data, c.q);
  core::tipJacobian(model(), data, J6);
  J = J6;
  s.reset();
  s.addLevel(J, c.xdot);
}

// Regular cases must have no damped direction, near-singular cases exactly one; both solvers
// must agree on every case kept. Returns the cases kept; aborts with a message otherwise.
std::vector<Case> checkedCases(const std::vector<Case>& all, int want_damped, const char* set) {
  core::KinematicData data(model());
  core::Jacobian6 J6;
  TaskJacobian J;
  StackSolver s(model().numJoints(), kEps);
  KDL::ChainIkSolverVel_wdls kdl(chain(), kEps);
  kdl.setLambda(kEps);
  KDL::JntArray qdot(chain().getNrOfJoints());
  std::vector<Case> kept;
  double worst = 0.0;
  for (const Case& c : all) {
    core::forwardKinematics(model(), data, c.q);
    core::tipJacobian(model(), data, J6);
    if (dampedDirections(J6) != want_damped) continue;
    kittStep(data, J6, J, s, c);
    const int rc = kdl.CartToJnt(c.q_kdl, c.xdot_kdl, qdot);
    if (rc < 0) {
      std::fprintf(stderr, "bench_ik_peer: KDL wdls failed (%d) on a %s case\n", rc, set);
      std::abort();
    }
    const double e = (s.qdot() - qdot.data).lpNorm<Eigen::Infinity>();
    worst = std::max(worst, e);
    if (!(e <= kTolerance)) {
      std::fprintf(stderr,
                   "bench_ik_peer: kitt and KDL disagree on a %s case: |dq_dot|_inf = %.3g rad/s "
                   "> %.0e\n",
                   set, e, kTolerance);
      std::abort();
    }
    kept.push_back(c);
  }
  if (kept.size() < 16) {
    std::fprintf(stderr, "bench_ik_peer: only %zu %s cases (want >= 16)\n", kept.size(), set);
    std::abort();
  }
  std::fprintf(stderr, "bench_ik_peer: %s: %zu cases agree, max |dq_dot|_inf = %.2e rad/s\n", set,
               kept.size(), worst);
  return kept;
}

const std::vector<Case>& regularCases() {
  static const std::vector<Case> c =
      checkedCases(makeCases(randomConfigurations(model(), 64), 3), 0, "regular");
  return c;
}
const std::vector<Case>& singularCases() {
  static const std::vector<Case> c =
      checkedCases(makeCases(nearSingular(model(), 256), 5), 1, "near-singular");
  return c;
}

void runKitt(benchmark::State& state, const std::vector<Case>& cases) {
  core::KinematicData data(model());
  core::Jacobian6 J6;
  TaskJacobian J;
  StackSolver s(model().numJoints(), kEps);
  size_t i = 0;
  for (auto _ : state) {
    kittStep(data, J6, J, s, cases[i++ % cases.size()]);
    benchmark::DoNotOptimize(s.qdot().data());
  }
  state.counters["cases"] = static_cast<double>(cases.size());
}

void runKdl(benchmark::State& state, const std::vector<Case>& cases) {
  KDL::ChainIkSolverVel_wdls kdl(chain(), kEps);
  kdl.setLambda(kEps);
  KDL::JntArray qdot(chain().getNrOfJoints());
  size_t i = 0;
  for (auto _ : state) {
    const Case& c = cases[i++ % cases.size()];
    kdl.CartToJnt(c.q_kdl, c.xdot_kdl, qdot);
    benchmark::DoNotOptimize(qdot.data.data());
  }
  state.counters["cases"] = static_cast<double>(cases.size());
}

void BM_Kitt_DlsIkStep_Regular(benchmark::State& state) { runKitt(state, regularCases()); }
void BM_Kdl_WdlsIkStep_Regular(benchmark::State& state) { runKdl(state, regularCases()); }
void BM_Kitt_DlsIkStep_NearSingular(benchmark::State& state) { runKitt(state, singularCases()); }
void BM_Kdl_WdlsIkStep_NearSingular(benchmark::State& state) { runKdl(state, singularCases()); }
BENCHMARK(BM_Kitt_DlsIkStep_Regular);
BENCHMARK(BM_Kdl_WdlsIkStep_Regular);
BENCHMARK(BM_Kitt_DlsIkStep_NearSingular);
BENCHMARK(BM_Kdl_WdlsIkStep_NearSingular);

}  // namespace
}  // namespace kitt::bench

int main(int argc, char** argv) {
  // Agreement first, before any timing.
  kitt::bench::regularCases();
  kitt::bench::singularCases();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
