// Builds a KinematicModel from a URDF serial chain with urdfdom. Setup time only: allocates and
// throws ConfigError with messages that name the file, the element and the problem.

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "kitt/core/check.hpp"
#include "kitt/core/kinematics.hpp"

namespace kitt::core {

namespace {

// Collects what urdfdom reports through console_bridge while parsing, so that the exception
// carries the parser's reason instead of an unrelated line on stderr.
class CapturingOutput : public console_bridge::OutputHandler {
 public:
  CapturingOutput() { console_bridge::useOutputHandler(this); }
  ~CapturingOutput() override { console_bridge::restorePreviousOutputHandler(); }
  CapturingOutput(const CapturingOutput&) = delete;
  CapturingOutput& operator=(const CapturingOutput&) = delete;

  void log(const std::string& text, console_bridge::LogLevel level, const char* /*filename*/,
           int /*line*/) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) {
      if (!messages_.empty()) messages_ += "; ";
      messages_ += text;
    }
  }
  const std::string& messages() const { return messages_; }

 private:
  std::string messages_;
};

Isometry3 toIsometry(const urdf::Pose& pose) {
  Isometry3 X = Isometry3::Identity();
  const Eigen::Quaterniond rotation(pose.rotation.w, pose.rotation.x, pose.rotation.y,
                                    pose.rotation.z);
  X.linear() = rotation.normalized().toRotationMatrix();
  X.translation() = Vector3(pose.position.x, pose.position.y, pose.position.z);
  return X;
}

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}

// Inertia of a link about its COM, in the link frame, from the URDF inertial element.
BodyInertial linkInertial(const std::string& source, const urdf::Link& link) {
  BodyInertial out;
  if (!link.inertial) return out;
  const urdf::Inertial& in = *link.inertial;
  const std::string where = source + ": link '" + link.name + "' <inertial>: ";
  if (!std::isfinite(in.mass) || in.mass < 0.0) {
    throw ConfigError(where + "mass must be finite and >= 0, got " + fmt(in.mass));
  }
  Matrix3 I_com_I;
  I_com_I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
  if (!I_com_I.allFinite()) throw ConfigError(where + "inertia has a non-finite entry");
  if (in.mass > 0.0 && I_com_I.isZero(0.0)) {
    throw ConfigError(where + "has mass " + fmt(in.mass) +
                      " kg but no <inertia> (all moments are zero)");
  }
  if (in.mass > 0.0) {
    const Eigen::SelfAdjointEigenSolver<Matrix3> eig(I_com_I);
    const double smallest = eig.eigenvalues().minCoeff();
    if (!(smallest > 0.0)) {
      throw ConfigError(where + "inertia is not positive definite (smallest eigenvalue " +
                        fmt(smallest) + " kg m^2, must be > 0)");
    }
    // Triangle inequality of principal moments (a physical rigid body satisfies it).
    const Eigen::Vector3d m = eig.eigenvalues();
    if (m(0) + m(1) < m(2) * (1.0 - 1e-9)) {
      throw ConfigError(where + "principal moments " + fmt(m(0)) + ", " + fmt(m(1)) + ", " +
                        fmt(m(2)) + " violate the triangle inequality (not a rigid body)");
    }
  }
  const Isometry3 X_LI = toIsometry(in.origin);
  out.mass = in.mass;
  out.com_B = X_LI.translation();
  out.I_Bcom_B = X_LI.linear() * I_com_I * X_LI.linear().transpose();
  return out;
}

void lumpInto(BodyInertial& acc, const BodyInertial& add, const Isometry3& X_BA) {
  acc = lumpInertials(acc, add, X_BA);
}

}  // namespace

BodyInertial lumpInertials(const BodyInertial& acc, const BodyInertial& add,
                           const Isometry3& X_BA) {
  if (add.mass <= 0.0) return acc;
  BodyInertial out;
  const double m = acc.mass + add.mass;
  const Vector3 c_add = X_BA * add.com_B;
  const Vector3 c = (acc.mass * acc.com_B + add.mass * c_add) / m;
  const Matrix3 I_add = X_BA.linear() * add.I_Bcom_B * X_BA.linear().transpose();
  // Parallel-axis theorem: move both inertias to the common COM.
  auto shift = [](double mass, const Vector3& d) {
    return mass * (d.squaredNorm() * Matrix3::Identity() - d * d.transpose());
  };
  out.I_Bcom_B = acc.I_Bcom_B + shift(acc.mass, acc.com_B - c) + I_add + shift(add.mass, c_add - c);
  out.com_B = c;
  out.mass = m;
  return out;
}

KinematicModel KinematicModel::withBodyInertial(int b, const BodyInertial& inertial) const {
  const std::string where = source_ + ": body " + std::to_string(b);
  if (b < 1 || b > numJoints()) {
    throw ConfigError(where + ": expected a moving body 1.." + std::to_string(numJoints()));
  }
  if (!std::isfinite(inertial.mass) || inertial.mass < 0.0) {
    throw ConfigError(where + " (" + bodyName(b) + "): mass " + fmt(inertial.mass) +
                      " kg, expected finite and >= 0");
  }
  if (!inertial.com_B.allFinite() || !inertial.I_Bcom_B.allFinite()) {
    throw ConfigError(where + " (" + bodyName(b) + "): non-finite centre of mass or inertia");
  }
  if (inertial.mass > 0.0) {
    const Matrix3& I = inertial.I_Bcom_B;
    const double smallest = Eigen::SelfAdjointEigenSolver<Matrix3>(I).eigenvalues().minCoeff();
    if (!I.isApprox(I.transpose(), 1e-12) || !(smallest > 0.0)) {
      throw ConfigError(where + " (" + bodyName(b) + "): inertia not symmetric positive " +
                        "definite (smallest eigenvalue " + fmt(smallest) + " kg m^2)");
    }
  }
  KinematicModel out = *this;
  out.inertials_[static_cast<size_t>(b)] = inertial;
  return out;
}

// Friend of KinematicModel: the only code that fills it.
class UrdfChainBuilder {
 public:
  static KinematicModel build(const urdf::ModelInterface& urdf, const std::string& source,
                              const std::string& base_name, const std::string& tip_name) {
    const auto base = urdf.getLink(base_name);
    if (!base) throw ConfigError(source + ": base link '" + base_name + "' not found");
    const auto tip = urdf.getLink(tip_name);
    if (!tip) throw ConfigError(source + ": tip link '" + tip_name + "' not found");

    // Path tip -> base through parents.
    std::vector<urdf::LinkConstSharedPtr> path;
    for (urdf::LinkConstSharedPtr l = tip; l; l = l->getParent()) {
      path.push_back(l);
      if (l->name == base_name) break;
    }
    if (path.back()->name != base_name) {
      throw ConfigError(source + ": tip link '" + tip_name + "' is not below base link '" +
                        base_name + "'");
    }
    std::reverse(path.begin(), path.end());

    KinematicModel model;
    model.source_ = source;
    model.links_.push_back(LinkFrame{base_name, 0, Isometry3::Identity()});
    model.body_links_.push_back(0);
    model.inertials_.push_back(linkInertial(source, *base));

    int body = 0;
    Isometry3 X_BL = Isometry3::Identity();  // current link in its body's frame
    for (size_t i = 1; i < path.size(); ++i) {
      const urdf::Link& link = *path[i];
      const urdf::Joint& joint = *link.parent_joint;
      const std::string where = source + ": joint '" + joint.name + "'";
      const Isometry3 X_PJ = toIsometry(joint.parent_to_joint_origin_transform);
      if (joint.type == urdf::Joint::FIXED) {
        X_BL = X_BL * X_PJ;
        model.links_.push_back(LinkFrame{link.name, body, X_BL});
        lumpInto(model.inertials_[static_cast<size_t>(body)], linkInertial(source, link), X_BL);
        continue;
      }
      if (joint.type != urdf::Joint::REVOLUTE && joint.type != urdf::Joint::CONTINUOUS) {
        throw ConfigError(where + ": type " + typeName(joint.type) +
                          " is not supported (only revolute, continuous and fixed)");
      }
      if (model.numJoints() >= kMaxJoints) {
        throw ConfigError(source + ": the chain has more than kMaxJoints = " +
                          std::to_string(kMaxJoints) + " movable joints");
      }
      const Vector3 axis(joint.axis.x, joint.axis.y, joint.axis.z);
      if (!axis.allFinite() || axis.norm() < 1e-12) {
        throw ConfigError(where + " <axis>: must be a non-zero vector");
      }
      model.joint_names_.push_back(joint.name);
      model.joint_types_.push_back(joint.type == urdf::Joint::REVOLUTE ? JointType::kRevolute
                                                                       : JointType::kContinuous);
      model.limits_.push_back(limitsOf(joint, where));
      model.joint_origins_.push_back(X_BL * X_PJ);
      model.joint_axes_.push_back(axis.normalized());
      classifyLast(model);
      ++body;
      X_BL.setIdentity();
      model.links_.push_back(LinkFrame{link.name, body, X_BL});
      model.body_links_.push_back(static_cast<int>(model.links_.size()) - 1);
      model.inertials_.push_back(linkInertial(source, link));
    }
    if (model.numJoints() == 0) {
      throw ConfigError(source + ": no movable joint between '" + base_name + "' and '" +
                        tip_name + "'");
    }
    model.tip_link_ = static_cast<int>(model.links_.size()) - 1;

    // Subtrees hanging off the chain: fixed ones are lumped (sensors, flanges); a movable joint
    // there would make the arm a tree, which this model does not describe.
    for (size_t i = 0; i < path.size(); ++i) {
      const auto& on_path = path[i];
      const int b = model.findBody(on_path->name);
      const Isometry3 X_BL_on = model.link(model.findLink(on_path->name)).X_BL;
      for (const auto& child : on_path->child_links) {
        if (i + 1 < path.size() && child->name == path[i + 1]->name) continue;
        if (i + 1 == path.size()) continue;  // below the tip: not part of the chain
        lumpSubtree(model, source, *child, b, X_BL_on);
      }
    }
    return model;
  }

 private:
  static const char* typeName(int type) {
    switch (type) {
      case urdf::Joint::PRISMATIC: return "prismatic";
      case urdf::Joint::FLOATING: return "floating";
      case urdf::Joint::PLANAR: return "planar";
      default: return "unknown";
    }
  }

  // Records whether the newest joint's axis is a coordinate axis and its origin a pure
  // translation, so that forward kinematics can skip the general products.
  static void classifyLast(KinematicModel& model) {
    const Vector3& a = model.joint_axes_.back();
    int kind = 3;
    double sign = 1.0;
    for (int k = 0; k < 3; ++k) {
      if (std::abs(std::abs(a(k)) - 1.0) < 1e-15) {
        kind = k;
        sign = a(k) > 0.0 ? 1.0 : -1.0;
      }
    }
    model.axis_kinds_.push_back(kind);
    model.axis_signs_.push_back(sign);
    model.origin_translations_.push_back(
        model.joint_origins_.back().linear().isIdentity(0.0));
  }

  static JointLimits limitsOf(const urdf::Joint& joint, const std::string& where) {
    if (!joint.limits) {
      throw ConfigError(where + ": no <limit>; velocity and effort limits are required");
    }
    const urdf::JointLimits& l = *joint.limits;
    JointLimits out;
    if (joint.type == urdf::Joint::CONTINUOUS) {
      out.lower = -std::numeric_limits<double>::infinity();
      out.upper = std::numeric_limits<double>::infinity();
    } else {
      if (!std::isfinite(l.lower) || !std::isfinite(l.upper) || !(l.lower < l.upper)) {
        throw ConfigError(where + " <limit>: lower (" + fmt(l.lower) + ") must be < upper (" +
                          fmt(l.upper) + "), both finite");
      }
      out.lower = l.lower;
      out.upper = l.upper;
    }
    if (!(l.velocity > 0.0) || !std::isfinite(l.velocity)) {
      throw ConfigError(where + " <limit>: velocity must be > 0, got " + fmt(l.velocity));
    }
    if (!(l.effort > 0.0) || !std::isfinite(l.effort)) {
      throw ConfigError(where + " <limit>: effort must be > 0, got " + fmt(l.effort));
    }
    out.velocity = l.velocity;
    out.effort = l.effort;
    return out;
  }

  static void lumpSubtree(KinematicModel& model, const std::string& source,
                          const urdf::Link& link, int body, const Isometry3& X_BP) {
    const urdf::Joint& joint = *link.parent_joint;
    if (joint.type != urdf::Joint::FIXED) {
      throw ConfigError(source + ": joint '" + joint.name + "' branches off the chain at link '" +
                        joint.parent_link_name +
                        "' and is movable; only serial chains are supported");
    }
    const Isometry3 X_BL = X_BP * toIsometry(joint.parent_to_joint_origin_transform);
    lumpInto(model.inertials_[static_cast<size_t>(body)], linkInertial(source, link), X_BL);
    for (const auto& child : link.child_links) lumpSubtree(model, source, *child, body, X_BL);
  }
};

KinematicModel KinematicModel::fromUrdfString(const std::string& xml,
                                              const std::string& base_link,
                                              const std::string& tip_link,
                                              const std::string& source) {
  urdf::ModelInterfaceSharedPtr urdf;
  std::string parser_messages;
  {
    CapturingOutput capture;
    urdf = urdf::parseURDF(xml);
    parser_messages = capture.messages();
  }
  if (!urdf) {
    throw ConfigError(source + ": URDF parse error: " +
                      (parser_messages.empty() ? std::string("(no reason given)")
                                               : parser_messages));
  }
  return UrdfChainBuilder::build(*urdf, source, base_link, tip_link);
}

KinematicModel KinematicModel::fromUrdfFile(const std::string& path, const std::string& base_link,
                                            const std::string& tip_link) {
  std::ifstream file(path);
  if (!file) throw ConfigError(path + ": cannot open URDF file (missing or unreadable)");
  std::stringstream text;
  text << file.rdbuf();
  return fromUrdfString(text.str(), base_link, tip_link, path);
}

}  // namespace kitt::core
