#pragma once
// The same chain as a KinematicModel, built in Orocos KDL, for the peer benchmark.

#include <kdl/chain.hpp>
#include <kdl/frames.hpp>

#include "kitt/core/kinematics.hpp"

namespace kitt::bench {

// KDL segment pose = joint.pose(q) * f_tip, with the joint rotating about an axis through the
// segment root. kitt: X_W(j+1) = X_W(j) * O_j * R(a_j, q_j). So a fixed segment carries O_0, and
// segment j rotates about a_j and then carries O_(j+1) (the tip link's offset for the last).
inline KDL::Frame toKdl(const core::Isometry3& X) {
  const core::Matrix3& R = X.linear();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                                  R(2, 1), R(2, 2)),
                    KDL::Vector(X.translation().x(), X.translation().y(), X.translation().z()));
}

inline KDL::Chain toKdlChain(const core::KinematicModel& model) {
  KDL::Chain chain;
  chain.addSegment(KDL::Segment("origin", KDL::Joint(KDL::Joint::None),
                                toKdl(model.jointOrigin(0))));
  for (int j = 0; j < model.numJoints(); ++j) {
    const core::Vector3& a = model.jointAxis(j);
    const core::Isometry3 next = j + 1 < model.numJoints()
                                     ? model.jointOrigin(j + 1)
                                     : model.link(model.tipLink()).X_BL;
    chain.addSegment(KDL::Segment(
        model.bodyName(j + 1),
        KDL::Joint(model.jointName(j), KDL::Vector::Zero(), KDL::Vector(a.x(), a.y(), a.z()),
                   KDL::Joint::RotAxis),
        toKdl(next)));
  }
  return chain;
}

}  // namespace kitt::bench
