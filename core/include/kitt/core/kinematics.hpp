#pragma once
/// @file
/// Kinematics of a serial chain loaded from URDF: a const KinematicModel (structure, limits,
/// inertias) and a KinematicData (preallocated buffers of one configuration), used by free
/// functions (the Model/Data split).
///
/// Frames (monogram notation): W is the world frame, which is the base link's frame (the robot
/// base frame); B_b is the frame of body b; L a URDF link frame; X_AB the pose of B in A.
///
/// Bodies and joints: the chain between the base and the tip link has n movable joints
/// (revolute or continuous). Body 0 is the base; joint j (0..n-1) moves body j+1, whose frame is
/// the URDF frame of the joint's child link. Links attached by fixed joints are folded into the
/// body they are rigidly attached to (their frame is kept as a link frame, their mass is lumped).

#include <string>
#include <vector>

#include "kitt/core/types.hpp"

namespace kitt::core {

/// Type of a movable joint.
enum class JointType { kRevolute, kContinuous };

/// Limits of one joint (from the URDF <limit> element).
struct JointLimits {
  double lower = 0.0;     ///< rad; -inf for continuous joints
  double upper = 0.0;     ///< rad; +inf for continuous joints
  double velocity = 0.0;  ///< rad/s, > 0
  double effort = 0.0;    ///< Nm, > 0
};

/// Lumped inertia of a body: mass (kg), centre of mass in the body frame (m), and the rotational
/// inertia about the centre of mass in body axes (kg m^2).
struct BodyInertial {
  double mass = 0.0;
  Vector3 com_B = Vector3::Zero();
  Matrix3 I_Bcom_B = Matrix3::Zero();
};

/// @p acc with @p add lumped into it (both rigidly attached to one body): masses add, the
/// centre of mass is their weighted mean and the inertias are moved to it by the parallel-axis
/// theorem. @p add is given in frame A, placed in the body's frame by X_BA. RT-safe: yes.
BodyInertial lumpInertials(const BodyInertial& acc, const BodyInertial& add,
                           const Isometry3& X_BA = Isometry3::Identity());

/// A URDF link frame on the chain: the body it belongs to and its pose in that body's frame.
struct LinkFrame {
  std::string name;
  int body = 0;
  Isometry3 X_BL = Isometry3::Identity();
};

/// Structure of a serial chain; const after construction and shareable across threads.
class KinematicModel {
 public:
  /// Load the chain between @p base_link and @p tip_link from a URDF file.
  /// @throws ConfigError naming the file, the element and what is wrong: file missing, parse
  ///   error, unknown link, tip not below base, a joint type other than revolute/continuous/fixed,
  ///   a branch with movable joints, a movable joint without limits or with non-positive
  ///   velocity/effort limits or lower > upper, a zero axis, a link with mass but no inertia,
  ///   a negative mass, a non-positive-definite inertia, more than kMaxJoints joints.
  static KinematicModel fromUrdfFile(const std::string& path, const std::string& base_link,
                                     const std::string& tip_link);

  /// Same as fromUrdfFile, from URDF text; @p source names it in error messages.
  static KinematicModel fromUrdfString(const std::string& xml, const std::string& base_link,
                                       const std::string& tip_link,
                                       const std::string& source = "<urdf string>");

  int numJoints() const { return static_cast<int>(joint_names_.size()); }
  int numBodies() const { return numJoints() + 1; }

  const std::string& source() const { return source_; }
  const std::string& baseLinkName() const { return links_[0].name; }
  const std::string& tipLinkName() const { return links_[static_cast<size_t>(tip_link_)].name; }

  const std::string& jointName(int j) const { return joint_names_.at(static_cast<size_t>(j)); }
  const std::vector<std::string>& jointNames() const { return joint_names_; }
  JointType jointType(int j) const { return joint_types_.at(static_cast<size_t>(j)); }
  const JointLimits& jointLimits(int j) const { return limits_.at(static_cast<size_t>(j)); }

  /// Lower / upper position limits (rad), velocity (rad/s) and effort (Nm) limits, size n.
  JointVector lowerLimits() const;
  JointVector upperLimits() const;
  JointVector velocityLimits() const;
  JointVector effortLimits() const;

  /// Pose of joint j's frame in its parent body's frame at q = 0 (X_{B_j J_j}).
  const Isometry3& jointOrigin(int j) const { return joint_origins_.at(static_cast<size_t>(j)); }
  /// Unit rotation axis of joint j in its own frame (= in body j+1's frame).
  const Vector3& jointAxis(int j) const { return joint_axes_.at(static_cast<size_t>(j)); }

  /// How joint j's axis is stored for fast kinematics: 0, 1, 2 for +-x, +-y, +-z (with sign
  /// axisSign(j)), 3 for a general axis.
  int axisKind(int j) const { return axis_kinds_[static_cast<size_t>(j)]; }
  double axisSign(int j) const { return axis_signs_[static_cast<size_t>(j)]; }
  /// True when joint j's origin has no rotation (a pure translation).
  bool originIsTranslation(int j) const { return origin_translations_[static_cast<size_t>(j)]; }

  /// Lumped inertia of body b (0 = base).
  const BodyInertial& bodyInertial(int b) const { return inertials_.at(static_cast<size_t>(b)); }

  /// URDF name of body b: the child link of joint b-1 (the base link for b = 0).
  const std::string& bodyName(int b) const;

  /// End point of body b in its own frame (m): the origin of the next joint, or of the tip link
  /// for the last body. This is where a contact on the body is assumed to be.
  Vector3 bodyEndPoint(int b) const;

  /// All link frames on the chain (base first, tip included).
  const std::vector<LinkFrame>& links() const { return links_; }
  /// Index into links() of @p name, or -1 when the link is not on the chain.
  int findLink(const std::string& name) const;
  /// Index into links() of @p name. @throws ConfigError when the link is not on the chain.
  int linkIndex(const std::string& name) const;
  const LinkFrame& link(int index) const { return links_.at(static_cast<size_t>(index)); }
  int tipLink() const { return tip_link_; }

  /// Body whose URDF name is @p name (a link folded into a body maps to that body), or -1.
  int findBody(const std::string& name) const;

  /// A copy of this model whose body @p b (1..n) has @p inertial instead (a different payload,
  /// a mis-estimated link: the model a controller or an observer believes in).
  /// @throws ConfigError naming the body and the value when b is out of range, the mass is
  ///   negative or not finite, the centre of mass not finite, or the inertia of a body with mass
  ///   not symmetric positive definite. RT-safe: no.
  KinematicModel withBodyInertial(int b, const BodyInertial& inertial) const;

 private:
  KinematicModel() = default;
  friend class UrdfChainBuilder;

  std::string source_;
  std::vector<std::string> joint_names_;
  std::vector<JointType> joint_types_;
  std::vector<JointLimits> limits_;
  std::vector<Isometry3> joint_origins_;
  std::vector<Vector3> joint_axes_;
  std::vector<int> axis_kinds_;
  std::vector<double> axis_signs_;
  std::vector<bool> origin_translations_;
  std::vector<BodyInertial> inertials_;
  std::vector<int> body_links_;  // index into links_ of each body's own link
  std::vector<LinkFrame> links_;
  int tip_link_ = 0;
};

/// Buffers for one configuration of a KinematicModel. Construct once (allocates), then use
/// without allocation. The `valid` flag tells whether the poses belong to `q`.
struct KinematicData {
  explicit KinematicData(const KinematicModel& model);

  int num_joints = 0;
  /// Configuration the poses were computed for (rad), size n.
  JointVector q;
  /// True once forwardKinematics filled the buffers for q.
  bool valid = false;
  /// Pose of every body in the world frame, size n + 1 (X_WB_b).
  std::vector<Isometry3> X_WB;
  /// Joint axes (unit) and joint origins in the world frame, size n.
  std::vector<Vector3> axis_W;
  std::vector<Vector3> p_WJ;
};

/// Forward kinematics of every body frame for @p q (rad, size n).
/// @pre q.size() == model.numJoints() (always checked: a programmer error aborts).
/// RT-safe: yes (no allocation).
void forwardKinematics(const KinematicModel& model, KinematicData& data,
                       const Eigen::Ref<const Eigen::VectorXd>& q);

/// Pose of link @p link (index into model.links()) in the world frame, X_WL.
/// @pre data.valid. RT-safe: yes.
Isometry3 linkPose(const KinematicModel& model, const KinematicData& data, int link);

/// Pose of the tip link in the world frame, X_WT. @pre data.valid. RT-safe: yes.
Isometry3 tipPose(const KinematicModel& model, const KinematicData& data);

/// World position of point P fixed in body @p body, given in that body's frame (p_BP, m).
/// @pre data.valid. RT-safe: yes.
Vector3 pointPosition(const KinematicData& data, int body, const Vector3& p_BP);

/// Geometric Jacobian of point P fixed in body @p body (p_BP in the body frame, m): 6 x n,
/// rows [v_WP; w_WB] in the world frame; columns of joints that do not move the body are zero.
/// @pre data.valid. RT-safe: yes (J is resized within its capacity).
void pointJacobian(const KinematicModel& model, const KinematicData& data, int body,
                   const Vector3& p_BP, Jacobian6& J_WP);

/// Positional part (3 x n) of pointJacobian. @pre data.valid. RT-safe: yes.
void pointPositionJacobian(const KinematicModel& model, const KinematicData& data, int body,
                           const Vector3& p_BP, Jacobian3& Jv_WP);

/// Geometric Jacobian (6 x n, world) of the tip link's origin. @pre data.valid. RT-safe: yes.
void tipJacobian(const KinematicModel& model, const KinematicData& data, Jacobian6& J_WT);

/// The wrench w = [f; m] (N, Nm; world; moment about the Jacobian's point) that explains the
/// joint torques tau = J^T w (Nm, size n), by damped least squares w = (J J^T + l^2 I)^-1 J tau
/// with l^2 = 1e-6 (well-defined at singularities). RT-safe: yes (fixed-size 6 x 6).
Vector6 wrenchFromJointTorques(const Jacobian6& J, const Eigen::Ref<const Eigen::VectorXd>& tau);

/// Geometric Jacobian (6 x n, world) of point P given in the frame of link @p link (p_LP, m).
/// @pre data.valid. RT-safe: yes.
void linkPointJacobian(const KinematicModel& model, const KinematicData& data, int link,
                       const Vector3& p_LP, Jacobian6& J_WP);

/// True when every q_i lies within [lower_i, upper_i] (continuous joints always do).
bool withinPositionLimits(const KinematicModel& model, const Eigen::Ref<const Eigen::VectorXd>& q);

}  // namespace kitt::core
