#include "kitt/core/kinematics.hpp"

#include <cmath>
#include <limits>

#include "kitt/core/check.hpp"

namespace kitt::core {


JointVector KinematicModel::lowerLimits() const {
  JointVector v(numJoints());
  for (int j = 0; j < numJoints(); ++j) v(j) = limits_[idx(j)].lower;
  return v;
}

JointVector KinematicModel::upperLimits() const {
  JointVector v(numJoints());
  for (int j = 0; j < numJoints(); ++j) v(j) = limits_[idx(j)].upper;
  return v;
}

JointVector KinematicModel::velocityLimits() const {
  JointVector v(numJoints());
  for (int j = 0; j < numJoints(); ++j) v(j) = limits_[idx(j)].velocity;
  return v;
}

JointVector KinematicModel::effortLimits() const {
  JointVector v(numJoints());
  for (int j = 0; j < numJoints(); ++j) v(j) = limits_[idx(j)].effort;
  return v;
}

const std::string& KinematicModel::bodyName(int b) const {
  KITT_DEMAND(b >= 0 && b < numBodies());
  return links_[idx(body_links_[idx(b)])].name;
}

Vector3 KinematicModel::bodyEndPoint(int b) const {
  KITT_DEMAND(b >= 0 && b < numBodies());
  if (b < numJoints()) return joint_origins_[idx(b)].translation();
  const LinkFrame& tip = links_[idx(tip_link_)];
  return tip.X_BL.translation();
}

int KinematicModel::findLink(const std::string& name) const {
  for (size_t i = 0; i < links_.size(); ++i) {
    if (links_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int KinematicModel::linkIndex(const std::string& name) const {
  const int i = findLink(name);
  if (i < 0) {
    throw ConfigError(source_ + ": link '" + name + "' is not on the chain from '" +
                      baseLinkName() + "' to '" + tipLinkName() + "'");
  }
  return i;
}

int KinematicModel::findBody(const std::string& name) const {
  const int i = findLink(name);
  return i < 0 ? -1 : links_[idx(i)].body;
}

KinematicData::KinematicData(const KinematicModel& model)
    : num_joints(model.numJoints()),
      q(JointVector::Zero(model.numJoints())),
      X_WB(idx(model.numBodies()), Isometry3::Identity()),
      axis_W(idx(model.numJoints()), Vector3::Zero()),
      p_WJ(idx(model.numJoints()), Vector3::Zero()) {}

void forwardKinematics(const KinematicModel& model, KinematicData& data,
                       const Eigen::Ref<const Eigen::VectorXd>& q) {
  const int n = model.numJoints();
  KITT_DEMAND(q.size() == n);
  KITT_DEMAND(data.num_joints == n);
  data.q = q;
  data.X_WB[0].setIdentity();
  for (int j = 0; j < n; ++j) {
    // X_W(j+1) = X_W(j) * X_(j)J * Rot(axis, q_j): the child frame is the joint frame rotated
    // about the joint axis (URDF convention). Coordinate axes and pure-translation origins (all
    // of the LWR's) take the short path: two columns of the rotation change.
    const Isometry3& X_WP = data.X_WB[idx(j)];
    const Isometry3& X_PJ = model.jointOrigin(j);
    const Vector3 p_WJ = X_WP.translation() + X_WP.linear() * X_PJ.translation();
    Matrix3 R_WJ;
    if (model.originIsTranslation(j)) {
      R_WJ = X_WP.linear();
    } else {
      R_WJ = X_WP.linear() * X_PJ.linear();
    }
    Isometry3& X_WC = data.X_WB[idx(j + 1)];
    X_WC.translation() = p_WJ;
    data.p_WJ[idx(j)] = p_WJ;
    const int kind = model.axisKind(j);
    if (kind < 3) {
      const double angle = model.axisSign(j) * q(j);
      const double c = std::cos(angle);
      const double s = std::sin(angle);
      const int a = (kind + 1) % 3;  // the two columns that turn, in right-handed order
      const int b = (kind + 2) % 3;
      auto R = X_WC.linear();  // a writable view of the rotation block
      R.col(kind) = R_WJ.col(kind);
      R.col(a) = c * R_WJ.col(a) + s * R_WJ.col(b);
      R.col(b) = c * R_WJ.col(b) - s * R_WJ.col(a);
      data.axis_W[idx(j)] = model.axisSign(j) * R_WJ.col(kind);
    } else {
      const Vector3& axis = model.jointAxis(j);
      X_WC.linear() = R_WJ * Eigen::AngleAxisd(q(j), axis).toRotationMatrix();
      data.axis_W[idx(j)] = R_WJ * axis;
    }
  }
  data.valid = true;
}

Isometry3 linkPose(const KinematicModel& model, const KinematicData& data, int link) {
  KITT_DEMAND(data.valid);
  const LinkFrame& l = model.link(link);
  return data.X_WB[idx(l.body)] * l.X_BL;
}

Isometry3 tipPose(const KinematicModel& model, const KinematicData& data) {
  return linkPose(model, data, model.tipLink());
}

Vector3 pointPosition(const KinematicData& data, int body, const Vector3& p_BP) {
  KITT_DEMAND(data.valid);
  KITT_DEMAND(body >= 0 && body < static_cast<int>(data.X_WB.size()));
  return data.X_WB[idx(body)] * p_BP;
}

void pointJacobian(const KinematicModel& model, const KinematicData& data, int body,
                   const Vector3& p_BP, Jacobian6& J_WP) {
  KITT_DEMAND(data.valid);
  KITT_DEMAND(body >= 0 && body < model.numBodies());
  const int n = model.numJoints();
  J_WP.setZero(6, n);
  const Vector3 p_WP = data.X_WB[idx(body)] * p_BP;
  // Joint j moves body j+1 and everything after it: column j is [z_j x (p - o_j); z_j].
  for (int j = 0; j < body; ++j) {
    const Vector3& z = data.axis_W[idx(j)];
    J_WP.block<3, 1>(0, j) = z.cross(p_WP - data.p_WJ[idx(j)]);
    J_WP.block<3, 1>(3, j) = z;
  }
}

void pointPositionJacobian(const KinematicModel& model, const KinematicData& data, int body,
                           const Vector3& p_BP, Jacobian3& Jv_WP) {
  KITT_DEMAND(data.valid);
  KITT_DEMAND(body >= 0 && body < model.numBodies());
  const int n = model.numJoints();
  Jv_WP.setZero(3, n);
  const Vector3 p_WP = data.X_WB[idx(body)] * p_BP;
  for (int j = 0; j < body; ++j) {
    Jv_WP.col(j) = data.axis_W[idx(j)].cross(p_WP - data.p_WJ[idx(j)]);
  }
}

void tipJacobian(const KinematicModel& model, const KinematicData& data, Jacobian6& J_WT) {
  const LinkFrame& tip = model.link(model.tipLink());
  pointJacobian(model, data, tip.body, tip.X_BL.translation(), J_WT);
}

Vector6 wrenchFromJointTorques(const Jacobian6& J, const Eigen::Ref<const Eigen::VectorXd>& tau) {
  constexpr double kDamping2 = 1e-6;
  Eigen::Matrix<double, 6, 6> A = J * J.transpose();
  A.diagonal().array() += kDamping2;
  const Vector6 b = J * tau;
  return A.ldlt().solve(b);
}

void linkPointJacobian(const KinematicModel& model, const KinematicData& data, int link,
                       const Vector3& p_LP, Jacobian6& J_WP) {
  const LinkFrame& l = model.link(link);
  pointJacobian(model, data, l.body, l.X_BL * p_LP, J_WP);
}

bool withinPositionLimits(const KinematicModel& model,
                          const Eigen::Ref<const Eigen::VectorXd>& q) {
  KITT_DEMAND(q.size() == model.numJoints());
  for (int j = 0; j < model.numJoints(); ++j) {
    const JointLimits& l = model.jointLimits(j);
    if (!(q(j) >= l.lower && q(j) <= l.upper)) return false;
  }
  return true;
}

}  // namespace kitt::core
