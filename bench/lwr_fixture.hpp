#pragma once
// The LWR 4+ model and seeded random configurations within its limits, for the benchmarks.

#include <random>
#include <string>
#include <vector>

#include "kitt/core/kinematics.hpp"

namespace kitt::bench {

inline core::KinematicModel lwrModel() {
  return core::KinematicModel::fromUrdfFile(
      std::string(KITT_SOURCE_DIR) + "/robots/lwr4plus.urdf", "link_0", "link_7");
}

inline std::vector<Eigen::VectorXd> randomConfigurations(const core::KinematicModel& model,
                                                         int count) {
  std::mt19937 rng(1);
  std::vector<Eigen::VectorXd> qs;
  for (int i = 0; i < count; ++i) {
    Eigen::VectorXd q(model.numJoints());
    for (int j = 0; j < model.numJoints(); ++j) {
      const auto& l = model.jointLimits(j);
      q(j) = std::uniform_real_distribution<double>(l.lower, l.upper)(rng);
    }
    qs.push_back(q);
  }
  return qs;
}

}  // namespace kitt::bench
