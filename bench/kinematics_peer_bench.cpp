// Peer benchmark: kitt's forward kinematics + tip Jacobian against Orocos KDL on the same LWR 4+
// chain, in the same run. The setup checks that both give the same pose and Jacobian first.

#include <benchmark/benchmark.h>

#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <stdexcept>
#include <string>

#include "kdl_peer.hpp"
#include "kitt/core/kinematics.hpp"
#include "lwr_fixture.hpp"

namespace kitt::core {
namespace {

KinematicModel lwr() { return bench::lwrModel(); }

std::vector<Eigen::VectorXd> configurations(const KinematicModel& model, int count) {
  return bench::randomConfigurations(model, count);
}

// Both libraries must agree before their times mean anything.
void checkAgreement(const KinematicModel& model, const KDL::Chain& chain,
                    const std::vector<Eigen::VectorXd>& qs) {
  KinematicData data(model);
  Jacobian6 J;
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainJntToJacSolver jac(chain);
  KDL::JntArray q_kdl(chain.getNrOfJoints());
  KDL::Frame X;
  KDL::Jacobian J_kdl(chain.getNrOfJoints());
  for (const auto& q : qs) {
    forwardKinematics(model, data, q);
    tipJacobian(model, data, J);
    q_kdl.data = q;
    fk.JntToCart(q_kdl, X);
    jac.JntToJac(q_kdl, J_kdl);
    const Vector3 p = tipPose(model, data).translation();
    const double e_p = (p - Vector3(X.p.x(), X.p.y(), X.p.z())).norm();
    const double e_J = (J - J_kdl.data).norm();
    if (e_p > 1e-12 || e_J > 1e-12) {
      throw std::runtime_error("kitt and KDL disagree: position " + std::to_string(e_p) +
                               " m, Jacobian " + std::to_string(e_J));
    }
  }
}

void BM_Kitt_FkAndTipJacobian(benchmark::State& state) {
  const KinematicModel model = lwr();
  KinematicData data(model);
  const auto qs = configurations(model, 64);
  checkAgreement(model, bench::toKdlChain(model), qs);
  Jacobian6 J;
  size_t i = 0;
  for (auto _ : state) {
    forwardKinematics(model, data, qs[i++ % qs.size()]);
    tipJacobian(model, data, J);
    benchmark::DoNotOptimize(J.data());
    benchmark::DoNotOptimize(data.X_WB.back());
  }
}
BENCHMARK(BM_Kitt_FkAndTipJacobian);

void BM_Kdl_FkAndTipJacobian(benchmark::State& state) {
  const KinematicModel model = lwr();
  const KDL::Chain chain = bench::toKdlChain(model);
  const auto qs = configurations(model, 64);
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainJntToJacSolver jac(chain);
  std::vector<KDL::JntArray> q_kdl;
  for (const auto& q : qs) {
    KDL::JntArray a(chain.getNrOfJoints());
    a.data = q;
    q_kdl.push_back(a);
  }
  KDL::Frame X;
  KDL::Jacobian J(chain.getNrOfJoints());
  size_t i = 0;
  for (auto _ : state) {
    const KDL::JntArray& q = q_kdl[i++ % q_kdl.size()];
    fk.JntToCart(q, X);
    jac.JntToJac(q, J);
    benchmark::DoNotOptimize(J.data.data());
    benchmark::DoNotOptimize(X.p.data);
  }
}
BENCHMARK(BM_Kdl_FkAndTipJacobian);

}  // namespace
}  // namespace kitt::core

BENCHMARK_MAIN();
