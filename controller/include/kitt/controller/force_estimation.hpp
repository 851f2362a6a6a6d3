#pragma once
/// @file
/// External force estimation from the external joint torques (Saveriano et al. 2015, Sec. IV-B):
/// the touched link is found by thresholding tau_ext (the torques of the joints after the contact
/// are ideally zero), the contact point is assumed at the end of that link, and the force f_e
/// (N, world, the force the human applies to the robot) solves tau_ext = J_C^T f_e by damped
/// least squares, J_C the 3 x n positional Jacobian of the contact point.
///
/// Contact link. Let j* be the last joint with |tau_j| > threshold_j. The literal rule gives the
/// body moved by j*, b = j* + 1 (link_{j*+1} on the LWR). But a force at the end of a later body
/// whose line of action meets (or is parallel to) the axes of the joints between j* and that body
/// loads none of them either: on the LWR the end point of every link lies on the axis of the next
/// z-joint (a3, a5, a7), the wrist axes a5, a6, a7 meet at one point, and a push along the
/// flange axis loads neither a6 nor a7. So every body b > j* is a candidate, each with the force
/// fitted at its end point and the residual |J_C^T f - tau| over all joints (the zero torques
/// of the joints after j* included). Going distally from b = j* + 1:
/// - a candidate whose end point coincides with the current choice (same point, e.g. the end of
///   link_6 and the flange link_7 origin) replaces it: the more distal link is reported;
/// - otherwise a candidate is taken only if its residual is smaller by more than
///   residual_margin (Nm): with 4 or more loaded joints the torques tell the points apart; with
///   fewer, every candidate fits exactly and the literal rule (b = j* + 1) stands.
///
/// What the estimate can and cannot see (documented behaviour, tested):
/// - A force at the end of link_1 (on the a1 axis) produces no joint torque: undetectable.
/// - With only 2 loaded joints (contacts on link_2 or link_3) J_C has rank 2: the force component
///   that produces no torque is unobservable and the minimum-norm force is returned; a contact on
///   link_3 is reported on link_2 (same torques). From 3 loaded joints on, f is recovered.
/// - Noise: a joint whose noise exceeds its threshold makes the detected link jump distally and
///   the estimated force then explains the proximal torques with the wrong lever arm. Thresholds
///   must exceed the torque noise of each joint (4 sigma recommended); noise of size sigma on
///   tau gives a force error of about sigma / sigma_min(J_C) (sigma_min ~ 0.1-0.4 m on the LWR).
///
/// RT-safe: estimate() does not allocate or throw.

#include <Eigen/Eigenvalues>

#include "kitt/core/kinematics.hpp"
#include "kitt/core/types.hpp"

namespace kitt::controller {

/// Parameters of the estimate (Nm, m).
struct ForceEstimationParams {
  core::JointVector torque_threshold;  ///< per joint, Nm, > 0
  double eps = 0.02;                   ///< singular-value floor of J_C^T's damped inverse, m
  double same_point_tolerance = 1e-3;  ///< end points closer than this are one point, m
  double residual_margin = 0.05;       ///< Nm, see the file comment
};

/// Result of one estimate.
struct ContactEstimate {
  bool in_contact = false;         ///< some joint torque exceeded its threshold
  int body = -1;                   ///< contact body (model body index), -1 for none
  int last_loaded_joint = -1;      ///< j*
  core::Vector3 p_BC = core::Vector3::Zero();  ///< contact point in the body frame, m
  core::Vector3 p_WC = core::Vector3::Zero();  ///< contact point, m, world
  core::Vector3 f_W = core::Vector3::Zero();   ///< estimated force on the robot, N, world
  double residual = 0.0;           ///< |J_C^T f - tau|, Nm
  double sigma_min = 0.0;          ///< smallest singular value of J_C, m (eps if larger)
};

/// The estimator: preallocated scratch. Construct once (no allocation afterwards).
class ForceEstimator {
 public:
  explicit ForceEstimator(const core::KinematicModel& model);

  /// Estimate the contact from @p tau_ext (Nm, size n) at the configuration of @p data.
  /// @pre data.valid, params.torque_threshold.size() == n. RT-safe: yes.
  void estimate(const core::KinematicModel& model, const core::KinematicData& data,
                const Eigen::Ref<const Eigen::VectorXd>& tau_ext,
                const ForceEstimationParams& params, ContactEstimate& out);

  /// Force and residual for a given contact point p_BC on @p body (no link detection).
  /// RT-safe: yes.
  void solveForce(const core::KinematicModel& model, const core::KinematicData& data, int body,
                  const core::Vector3& p_BC, const Eigen::Ref<const Eigen::VectorXd>& tau_ext,
                  double eps, core::Vector3& f_W, double& residual, double& sigma_min);

 private:
  core::Jacobian3 Jc_;
  core::JointVector tau_fit_;
  Eigen::SelfAdjointEigenSolver<core::Matrix3> eig_;
};

/// Default per-joint thresholds for the LWR (Nm), decreasing towards the wrist where lever arms
/// are short: [1.0, 1.0, 0.6, 0.6, 0.4, 0.25, 0.25] for 7 joints; 0.5 Nm for other counts. (A
/// contact at a link end point never loads the joint that moves it when that joint turns about
/// the link's own axis, e.g. a7 for the flange: its threshold only filters noise.)
core::JointVector defaultTorqueThresholds(int num_joints);

}  // namespace kitt::controller
