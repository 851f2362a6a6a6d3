// Per-stack prioritized IK with damped least squares, on the LWR and on random Jacobians.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "kitt/controller/prioritized_ik.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/test/allocation_counter.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::controller {
namespace {

constexpr double kEps = 0.02;

class LwrIk : public ::testing::Test {
 protected:
  LwrIk()
      : model_(core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7")),
        data_(model_) {}

  // A random configuration within 90 % of the limits.
  Eigen::VectorXd randomQ(std::mt19937& rng) {
    Eigen::VectorXd q(7);
    for (int j = 0; j < 7; ++j) {
      const auto& l = model_.jointLimits(j);
      q(j) = 0.9 * std::uniform_real_distribution<double>(l.lower, l.upper)(rng);
    }
    return q;
  }

  TaskJacobian eeJacobian() {
    core::Jacobian6 J;
    core::tipJacobian(model_, data_, J);
    return J;
  }

  TaskJacobian pointJacobian(int body) {
    core::Jacobian3 J;
    core::pointPositionJacobian(model_, data_, body, model_.bodyEndPoint(body), J);
    return J;
  }

  static double sigmaMin(const TaskJacobian& J) {
    Eigen::JacobiSVD<Eigen::MatrixXd> svd{Eigen::MatrixXd(J)};
    return svd.singularValues().minCoeff();
  }

  static TaskVector randomVector(int m, std::mt19937& rng, double scale) {
    TaskVector v(m);
    std::normal_distribution<double> normal(0.0, scale);
    for (int i = 0; i < m; ++i) v(i) = normal(rng);
    return v;
  }

  core::KinematicModel model_;
  core::KinematicData data_;
};

// [T_ee, T_ic] and [T_ic, T_ee] on the LWR: the first task is met exactly when its Jacobian is
// well conditioned, and the second level does not disturb it.
TEST_F(LwrIk, FirstTaskMetExactlyAndSecondDoesNotDisturbIt) {
  std::mt19937 rng(42);
  StackSolver top_only(7, kEps);
  StackSolver stack(7, kEps);
  int cases = 0;
  double worst_first = 0.0;
  double worst_disturbance = 0.0;
  while (cases < 1000) {
    core::forwardKinematics(model_, data_, randomQ(rng));
    const int contact_body = std::uniform_int_distribution<int>(3, 7)(rng);
    const TaskJacobian J_ee = eeJacobian();
    const TaskJacobian J_ic = pointJacobian(contact_body);
    const bool ee_first = cases % 2 == 0;
    const TaskJacobian& J1 = ee_first ? J_ee : J_ic;
    const TaskJacobian& J2 = ee_first ? J_ic : J_ee;
    if (sigmaMin(J1) < 2.0 * kEps) continue;  // away from singularities
    ++cases;
    const TaskVector x1 = randomVector(static_cast<int>(J1.rows()), rng, 0.2);
    const TaskVector x2 = randomVector(static_cast<int>(J2.rows()), rng, 0.2);
    top_only.reset();
    top_only.addLevel(J1, x1);
    stack.reset();
    const LevelReport r1 = stack.addLevel(J1, x1);
    EXPECT_FALSE(r1.damped);
    stack.addLevel(J2, x2);
    worst_first = std::max(worst_first, (J1 * stack.qdot() - x1).cwiseAbs().maxCoeff());
    worst_disturbance =
        std::max(worst_disturbance, (J1 * (stack.qdot() - top_only.qdot())).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(worst_first, 1e-9);
  EXPECT_LE(worst_disturbance, 1e-9);
}

// Random feasible stacks (total dimension <= n, well conditioned): every level is met exactly;
// the projector is symmetric with eigenvalues in [0, 1].
TEST(StackSolverRandom, FeasibleStacksMeetEveryLevel) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  StackSolver solver(7, 1e-3);
  int cases = 0;
  double worst = 0.0;
  double worst_projector = 0.0;
  while (cases < 1000) {
    const int m1 = std::uniform_int_distribution<int>(1, 4)(rng);
    const int m2 = std::uniform_int_distribution<int>(1, 7 - m1)(rng);
    TaskJacobian J1(m1, 7), J2(m2, 7);
    for (int i = 0; i < J1.size(); ++i) J1.data()[i] = normal(rng);
    for (int i = 0; i < J2.size(); ++i) J2.data()[i] = normal(rng);
    Eigen::MatrixXd stacked(m1 + m2, 7);
    stacked << J1, J2;
    if (Eigen::JacobiSVD<Eigen::MatrixXd>(stacked).singularValues().minCoeff() < 0.1) continue;
    ++cases;
    TaskVector x1(m1), x2(m2);
    for (int i = 0; i < m1; ++i) x1(i) = normal(rng);
    for (int i = 0; i < m2; ++i) x2(i) = normal(rng);
    solver.reset();
    solver.addLevel(J1, x1);
    solver.addLevel(J2, x2);
    worst = std::max(worst, (J1 * solver.qdot() - x1).cwiseAbs().maxCoeff());
    worst = std::max(worst, (J2 * solver.qdot() - x2).cwiseAbs().maxCoeff());
    const Eigen::MatrixXd N = solver.nullspace();
    worst_projector = std::max(worst_projector, (N - N.transpose()).cwiseAbs().maxCoeff());
    worst_projector = std::max(worst_projector, (N * N - N).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(worst, 1e-9);
  EXPECT_LE(worst_projector, 1e-9);
}

// At and near singular configurations (stretched arm, aligned wrist), the damped solution stays
// within the bound |residual| / eps per level, while the exact pseudo-inverse blows up.
TEST_F(LwrIk, DampedSolutionBoundedAtSingularConfigurations) {
  std::mt19937 rng(5);
  StackSolver stack(7, kEps);
  double worst_ratio = 0.0;
  double largest_exact = 0.0;
  for (int trial = 0; trial < 1000; ++trial) {
    Eigen::VectorXd q = randomQ(rng);
    // Straight elbow and/or straight wrist, exactly or within 1e-6 rad.
    const double offset = (trial % 3 == 0) ? 0.0 : 1e-6 * std::uniform_real_distribution<double>(-1, 1)(rng);
    if (trial % 2 == 0) q(3) = offset;
    if (trial % 4 < 2) q(5) = offset;
    if (trial % 5 == 0) { q(1) = 0.0; q(3) = offset; q(5) = 0.0; }  // fully stretched
    core::forwardKinematics(model_, data_, q);
    const TaskJacobian J_ee = eeJacobian();
    const TaskJacobian J_ic = pointJacobian(4);
    const TaskVector x1 = randomVector(6, rng, 1.0);
    const TaskVector x2 = randomVector(3, rng, 1.0);
    stack.reset();
    stack.addLevel(J_ee, x1);
    const double level1 = stack.qdot().norm();
    const double bound1 = x1.norm() / kEps;
    const core::JointVector after1 = stack.qdot();
    const double residual2 = (x2 - J_ic * after1).norm();
    stack.addLevel(J_ic, x2);
    const double level2 = (stack.qdot() - after1).norm();
    worst_ratio = std::max({worst_ratio, level1 / bound1, level2 / (residual2 / kEps)});
    ASSERT_TRUE(stack.qdot().allFinite());
    if (offset != 0.0) {
      const Eigen::MatrixXd pinv = Eigen::MatrixXd(J_ee).completeOrthogonalDecomposition().pseudoInverse();
      largest_exact = std::max(largest_exact, (pinv * Eigen::VectorXd(x1)).norm());
    }
  }
  EXPECT_LE(worst_ratio, 1.0 + 1e-9);
  // The undamped inverse is not bounded there: the bound above is a real constraint.
  EXPECT_GT(largest_exact, 100.0 / kEps);
}

TEST_F(LwrIk, SolverDoesNotAllocate) {
  std::mt19937 rng(9);
  core::forwardKinematics(model_, data_, randomQ(rng));
  const TaskJacobian J_ee = eeJacobian();
  const TaskJacobian J_ic = pointJacobian(4);
  const TaskVector x1 = randomVector(6, rng, 0.1);
  const TaskVector x2 = randomVector(3, rng, 0.1);
  StackSolver a(7, kEps);
  StackSolver b(7, kEps);
  test::AllocationCounter counter;
  for (int k = 0; k < 1000; ++k) {
    a.reset();
    a.addLevel(J_ee, x1);
    b = a;
    b.addLevel(J_ic, x2);
  }
  EXPECT_EQ(counter.allocations(), 0);
}

// addLastLevel gives addLevel's q_dot bit for bit (it only skips the projector update), on
// both paths: the stacks of the controller, near and away from singularities.
TEST_F(LwrIk, LastLevelGivesTheSameVelocityBitForBit) {
  std::mt19937 rng(13);
  StackSolver full(7, kEps);
  StackSolver last(7, kEps);
  int damped = 0;
  for (int trial = 0; trial < 500; ++trial) {
    Eigen::VectorXd q = randomQ(rng);
    if (trial % 4 == 0) q(3) = 1e-7;  // straight elbow: damped levels
    core::forwardKinematics(model_, data_, q);
    const TaskJacobian J_ee = eeJacobian();
    const TaskJacobian J_ic = pointJacobian(trial % 2 == 0 ? 4 : 7);
    const TaskVector x1 = randomVector(6, rng, 0.5);
    const TaskVector x2 = randomVector(3, rng, 0.5);
    for (const bool ic_first : {false, true}) {
      const TaskJacobian& J1 = ic_first ? J_ic : J_ee;
      const TaskJacobian& J2 = ic_first ? J_ee : J_ic;
      const TaskVector& a = ic_first ? x2 : x1;
      const TaskVector& b = ic_first ? x1 : x2;
      full.reset();
      last.reset();
      full.addLevel(J1, a);
      last.addLevel(J1, a);
      const core::JointMatrix N1 = last.nullspace();
      damped += full.addLevel(J2, b).damped ? 1 : 0;
      last.addLastLevel(J2, b);
      ASSERT_EQ(full.qdot(), last.qdot()) << "trial " << trial;
      EXPECT_EQ(last.nullspace(), N1);  // the skipped update: N_{k-1} kept
    }
  }
  EXPECT_GT(damped, 100);  // the eigendecomposition path is covered too
}

// The damped inverse of the header for a level below exact levels, from a full SVD of
// Jt = J N (n x n JacobiSVD in long double is not available in Eigen's fixed types, so double
// with singular values below 1e-9 treated as the structural zeros they are).
core::JointVector referenceLevel(const TaskJacobian& J, const TaskVector& x,
                                 const core::JointMatrix& N, const core::JointVector& qdot,
                                 double eps) {
  const Eigen::MatrixXd Jt = Eigen::MatrixXd(J) * Eigen::MatrixXd(N);
  const Eigen::VectorXd r = Eigen::VectorXd(x) - Eigen::MatrixXd(J) * Eigen::VectorXd(qdot);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Jt, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::VectorXd step = Eigen::VectorXd::Zero(Jt.cols());
  for (int i = 0; i < svd.singularValues().size(); ++i) {
    const double s = svd.singularValues()(i);
    if (s < 1e-9) continue;
    step += svd.matrixV().col(i) * (s / std::max(s * s, eps * eps)) *
            svd.matrixU().col(i).dot(r);
  }
  return qdot + step;
}

// The levels with more rows than the null space left to them ([T_ic, T_ee]: 6 rows in 4
// dimensions; [T_ee, T_ic]: 3 rows in 1) are solved in a basis of that null space; they must
// give the damped inverse of the header, in the damped and the undamped regime, and meet the
// first task exactly.
TEST_F(LwrIk, RankDeficientLevelsMatchTheSvdOfTheProjectedJacobian) {
  std::mt19937 rng(17);
  StackSolver solver(7, kEps);
  int basis_damped = 0, basis_exact = 0;
  double worst = 0.0;
  for (int trial = 0; trial < 400; ++trial) {
    Eigen::VectorXd q = randomQ(rng);
    if (trial % 3 == 0) q(5) = 1e-6 * (trial % 7);  // aligned wrist axes: damped directions
    core::forwardKinematics(model_, data_, q);
    const TaskJacobian J_ee = eeJacobian();
    const TaskJacobian J_ic = pointJacobian(trial % 2 == 0 ? 4 : 3);
    const TaskVector x_ee = randomVector(6, rng, 0.3);
    const TaskVector x_ic = randomVector(3, rng, 0.3);
    for (const bool ic_first : {false, true}) {
      const TaskJacobian& J1 = ic_first ? J_ic : J_ee;
      const TaskJacobian& J2 = ic_first ? J_ee : J_ic;
      const TaskVector& a = ic_first ? x_ic : x_ee;
      const TaskVector& b = ic_first ? x_ee : x_ic;
      solver.reset();
      if (solver.addLevel(J1, a).damped) continue;  // the basis needs an exact first level
      const core::JointMatrix N1 = solver.nullspace();
      const core::JointVector qdot1 = solver.qdot();
      const LevelReport rep = solver.addLastLevel(J2, b);
      EXPECT_TRUE(rep.damped);
      EXPECT_EQ(rep.sigma_min, 0.0);
      const core::JointVector ref = referenceLevel(J2, b, N1, qdot1, kEps);
      const double err = (solver.qdot() - ref).norm() / std::max(1.0, ref.norm());
      worst = std::max(worst, err);
      // Measured 6.6e-12 (GCC, release): the SVD reference's own rounding; other compilers
      // round differently.
      ASSERT_LE(err, 2e-11) << "trial " << trial << (ic_first ? " ic first" : " ee first");
      // The first task is untouched by the second level.
      ASSERT_LE((J1 * (solver.qdot() - qdot1)).norm(), 1e-9 * std::max(1.0, ref.norm()));
      const Eigen::VectorXd sv =
          Eigen::JacobiSVD<Eigen::MatrixXd>(Eigen::MatrixXd(J2) * Eigen::MatrixXd(N1))
              .singularValues();
      const double s_small = sv(7 - static_cast<int>(J1.rows()) - 1);
      (s_small < kEps ? basis_damped : basis_exact) += 1;
    }
  }
  EXPECT_GT(basis_damped, 20);  // both regimes of the basis path are exercised
  EXPECT_GT(basis_exact, 200);
  std::printf("worst relative difference to the SVD reference: %.2e\n", worst);
}

// A level below the basis path: after [T_ic, three rows of T_ee] (exact, 1 dimension left), a
// further 3-row task is solved in that 1-D basis; with the projector updates in between, the
// whole three-level stack must match the SVD reference level by level.
TEST(StackSolverBasis, ThreeLevelStackMatchesReferenceAndDoesNotAllocate) {
  std::mt19937 rng(23);
  std::normal_distribution<double> normal;
  StackSolver solver(7, 0.05);
  int checked = 0;
  for (int trial = 0; trial < 100; ++trial) {
    TaskJacobian J1(3, 7), J2(3, 7), J3(3, 7);
    for (int i = 0; i < 21; ++i) {
      J1.data()[i] = normal(rng);
      J2.data()[i] = normal(rng);
      J3.data()[i] = normal(rng);
    }
    TaskVector x1(3), x2(3), x3(3);
    for (int i = 0; i < 3; ++i) {
      x1(i) = normal(rng);
      x2(i) = normal(rng);
      x3(i) = normal(rng);
    }
    core::JointMatrix N2;
    core::JointVector qdot2;
    LevelReport r1, r2, r3;
    {
      test::AllocationCounter counter;
      solver.reset();
      r1 = solver.addLevel(J1, x1);
      r2 = solver.addLevel(J2, x2);
      N2 = solver.nullspace();
      qdot2 = solver.qdot();
      r3 = solver.addLevel(J3, x3);  // 3 rows, 1 dimension left: the basis path
      EXPECT_EQ(counter.allocations(), 0);
    }
    if (r1.damped || r2.damped) continue;
    EXPECT_TRUE(r3.damped);
    const core::JointVector ref = referenceLevel(J3, x3, N2, qdot2, 0.05);
    ASSERT_LE((solver.qdot() - ref).norm(), 1e-10 * std::max(1.0, ref.norm())) << trial;
    // The projector after the basis level: what is left of the 1-D null space.
    const Eigen::VectorXd z = Eigen::JacobiSVD<Eigen::MatrixXd>(
                                  Eigen::MatrixXd(N2), Eigen::ComputeFullU)
                                  .matrixU()
                                  .col(0);
    const double a2 = (Eigen::MatrixXd(J3) * z).squaredNorm();
    const double removed = a2 / std::max(a2, 0.05 * 0.05);
    const Eigen::MatrixXd N_expected = (1.0 - removed) * z * z.transpose();
    ASSERT_LE((Eigen::MatrixXd(solver.nullspace()) - N_expected).cwiseAbs().maxCoeff(), 1e-10)
        << trial;
    ++checked;
  }
  EXPECT_GT(checked, 80);
}

// Every task size, 1..6 (the controller's 3 and 6 have fixed-size kernels, the others share the
// capacity-bounded one), on both paths without allocating: a full-rank level is met exactly and
// undamped; a level whose rows repeat one row is damped and bounded by |residual| / eps.
TEST(StackSolverSizes, EverySizeOnBothPathsWithoutAllocating) {
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  constexpr double eps = 0.05;
  StackSolver solver(7, eps);
  for (int m = 1; m <= kMaxTaskDim; ++m) {
    TaskJacobian J(m, 7), J_rank1(m, 7);
    for (int i = 0; i < J.size(); ++i) J.data()[i] = normal(rng);
    for (int i = 0; i < m; ++i) J_rank1.row(i) = J.row(0);
    TaskVector x(m);
    for (int i = 0; i < m; ++i) x(i) = normal(rng);
    const double sigma = Eigen::JacobiSVD<Eigen::MatrixXd>(Eigen::MatrixXd(J)).singularValues().minCoeff();
    ASSERT_GT(sigma, eps) << "m = " << m;
    LevelReport full, rank1;
    core::JointVector qdot_full, qdot_rank1;
    {
      test::AllocationCounter counter;
      solver.reset();
      full = solver.addLevel(J, x);
      qdot_full = solver.qdot();
      solver.reset();
      rank1 = solver.addLevel(J_rank1, x);
      qdot_rank1 = solver.qdot();
      EXPECT_EQ(counter.allocations(), 0) << "m = " << m;
    }
    EXPECT_FALSE(full.damped) << "m = " << m;
    EXPECT_LE((J * qdot_full - x).cwiseAbs().maxCoeff(), 1e-9) << "m = " << m;
    if (m > 1) {
      EXPECT_TRUE(rank1.damped) << "m = " << m;
      EXPECT_LT(rank1.sigma_min, eps) << "m = " << m;
    }
    EXPECT_LE(qdot_rank1.norm(), x.norm() / eps + 1e-12) << "m = " << m;
  }
}

}  // namespace
}  // namespace kitt::controller
