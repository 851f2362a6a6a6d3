#include "kitt/controller/force_estimation.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include "kitt/core/check.hpp"
#include "positive_definite.hpp"

namespace kitt::controller {

core::JointVector defaultTorqueThresholds(int num_joints) {
  core::JointVector t = core::JointVector::Constant(num_joints, 0.5);
  if (num_joints == core::kLwrJoints) t << 1.0, 1.0, 0.6, 0.6, 0.4, 0.25, 0.25;
  return t;
}

ForceEstimator::ForceEstimator(const core::KinematicModel& model) {
  Jc_.setZero(3, model.numJoints());
  tau_fit_.setZero(model.numJoints());
}

void ForceEstimator::solveForce(const core::KinematicModel& model,
                                const core::KinematicData& data, int body,
                                const core::Vector3& p_BC,
                                const Eigen::Ref<const Eigen::VectorXd>& tau_ext, double eps,
                                core::Vector3& f_W, double& residual, double& sigma_min) {
  core::pointPositionJacobian(model, data, body, p_BC, Jc_);
  // f = (J^T)^# tau = U diag(1 / max(sigma^2, eps^2)) U^T J tau with J J^T = U diag(sigma^2) U^T:
  // damped least squares of tau = J^T f with the per-direction damping of prioritized_ik.hpp.
  const core::Matrix3 G = Jc_.lazyProduct(Jc_.transpose());
  const core::Vector3 b = Jc_.lazyProduct(tau_ext);
  const double eps2 = eps * eps;
  // Undamped fast path when every sigma^2 > eps^2 (G - eps^2 I positive definite): f = G^-1 J tau,
  // equal to the damped formula there. Otherwise the closed-form 3 x 3 eigendecomposition.
  if (detail::shiftedPositiveDefinite(G, eps2)) {
    f_W = G.llt().solve(b);
    sigma_min = eps;  // a lower bound
  } else {
    eig_.computeDirect(G, Eigen::ComputeEigenvectors);
    const core::Matrix3& U = eig_.eigenvectors();
    core::Vector3 y = U.transpose() * b;
    for (int i = 0; i < 3; ++i) y(i) /= std::max(eig_.eigenvalues()(i), eps2);
    f_W = U * y;
    sigma_min = std::sqrt(std::max(0.0, eig_.eigenvalues()(0)));
  }
  tau_fit_.noalias() = Jc_.transpose() * f_W;
  residual = (tau_fit_ - tau_ext).norm();
}

void ForceEstimator::estimate(const core::KinematicModel& model, const core::KinematicData& data,
                              const Eigen::Ref<const Eigen::VectorXd>& tau_ext,
                              const ForceEstimationParams& params, ContactEstimate& out) {
  const int n = model.numJoints();
  KITT_DEMAND(data.valid && tau_ext.size() == n && params.torque_threshold.size() == n);
  out = ContactEstimate{};
  int last = -1;
  for (int j = 0; j < n; ++j) {
    if (std::abs(tau_ext(j)) > params.torque_threshold(j)) last = j;
  }
  out.last_loaded_joint = last;
  if (last < 0) return;
  out.in_contact = true;

  // The literal rule: the body moved by the last loaded joint.
  int best = last + 1;
  core::Vector3 best_p_BC = model.bodyEndPoint(best);
  core::Vector3 best_p_WC = core::pointPosition(data, best, best_p_BC);
  core::Vector3 best_f;
  double best_residual = 0.0;
  double best_sigma = 0.0;
  solveForce(model, data, best, best_p_BC, tau_ext, params.eps, best_f, best_residual,
             best_sigma);

  // Later bodies can produce the same zero pattern: a force whose line of action meets the axes
  // of the joints between j* and the body (or is parallel to them) loads none of them. Their
  // residual over all joints tells whether the measured torques fit that point (see the header).
  for (int b = last + 2; b <= n; ++b) {
    const core::Vector3 p_BC = model.bodyEndPoint(b);
    const core::Vector3 p_WC = core::pointPosition(data, b, p_BC);
    core::Vector3 f;
    double residual = 0.0;
    double sigma = 0.0;
    solveForce(model, data, b, p_BC, tau_ext, params.eps, f, residual, sigma);
    const bool same_point = (p_WC - best_p_WC).norm() <= params.same_point_tolerance;
    if (same_point || residual < best_residual - params.residual_margin) {
      best = b;
      best_p_BC = p_BC;
      best_p_WC = p_WC;
      best_f = f;
      best_residual = residual;
      best_sigma = sigma;
    }
  }
  out.body = best;
  out.p_BC = best_p_BC;
  out.p_WC = best_p_WC;
  out.f_W = best_f;
  out.residual = best_residual;
  out.sigma_min = best_sigma;
}

}  // namespace kitt::controller
