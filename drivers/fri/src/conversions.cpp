#include "kitt/fri/conversions.hpp"

#include "kitt/core/check.hpp"

namespace kitt::fri {

int kukaCartesianIndex(int conventional_index) {
  KITT_DEMAND(conventional_index >= 0 && conventional_index < kCartVecSize);
  // KUKA lists the rotational part as Z, Y, X (its A, B, C angles); translation is unchanged.
  constexpr int kMap[kCartVecSize] = {0, 1, 2, 5, 4, 3};
  return kMap[conventional_index];
}

core::Jacobian6 jacobianFromKuka(const float (&jacobian)[kJacobianSize]) {
  core::Jacobian6 J(6, kNumJoints);
  for (int r = 0; r < 6; ++r) {
    const int kr = kukaCartesianIndex(r);
    for (int c = 0; c < kNumJoints; ++c) {
      J(r, c) = static_cast<double>(jacobian[kr * kNumJoints + c]);
    }
  }
  return J;
}

void jacobianToKuka(const core::Jacobian6& J, float (&jacobian)[kJacobianSize]) {
  KITT_DEMAND(J.cols() == kNumJoints);
  for (int r = 0; r < 6; ++r) {
    const int kr = kukaCartesianIndex(r);
    for (int c = 0; c < kNumJoints; ++c) {
      jacobian[kr * kNumJoints + c] = static_cast<float>(J(r, c));
    }
  }
}

core::Vector6 wrenchFromKuka(const float (&ft)[kCartVecSize]) {
  core::Vector6 w;
  for (int k = 0; k < kCartVecSize; ++k) w(k) = static_cast<double>(ft[kukaCartesianIndex(k)]);
  return w;
}

void wrenchToKuka(const core::Vector6& wrench, float (&ft)[kCartVecSize]) {
  for (int k = 0; k < kCartVecSize; ++k) ft[kukaCartesianIndex(k)] = static_cast<float>(wrench(k));
}

core::Isometry3 frameFromKuka(const float (&frame)[kFrameSize]) {
  core::Isometry3 X = core::Isometry3::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = static_cast<double>(frame[r * 4 + c]);
    X.translation()(r) = static_cast<double>(frame[r * 4 + 3]);
  }
  return X;
}

void frameToKuka(const core::Isometry3& X, float (&frame)[kFrameSize]) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) frame[r * 4 + c] = static_cast<float>(X.linear()(r, c));
    frame[r * 4 + 3] = static_cast<float>(X.translation()(r));
  }
}

core::JointMatrix massMatrixFromKuka(const float (&mass)[kMassMatrixSize]) {
  core::JointMatrix M(kNumJoints, kNumJoints);
  for (int r = 0; r < kNumJoints; ++r) {
    for (int c = 0; c < kNumJoints; ++c) M(r, c) = static_cast<double>(mass[r * kNumJoints + c]);
  }
  return M;
}

core::JointVector jointsFromKuka(const float (&values)[kNumJoints]) {
  core::JointVector q(kNumJoints);
  for (int i = 0; i < kNumJoints; ++i) q(i) = static_cast<double>(values[i]);
  return q;
}

void jointsToKuka(const core::JointVector& q, float (&values)[kNumJoints]) {
  KITT_DEMAND(q.size() == kNumJoints);
  for (int i = 0; i < kNumJoints; ++i) values[i] = static_cast<float>(q(i));
}

}  // namespace kitt::fri
