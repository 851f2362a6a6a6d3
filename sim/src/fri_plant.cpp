#include "kitt/sim/fri_plant.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "kitt/core/check.hpp"

namespace kitt::sim {

FriPlant::FriPlant(Simulator& sim) : sim_(sim), kin_(sim.model()) {
  if (sim.numJoints() != fri::kNumJoints) {
    throw core::ConfigError("fri plant: the chain has " + std::to_string(sim.numJoints()) +
                            " joints; FRI 1.x needs " + std::to_string(fri::kNumJoints));
  }
  input_.command.resize(sim.numJoints());
  input_.command.has_position = true;
  input_.command.tau.setZero(sim.numJoints());
  J_.resize(6, sim.numJoints());
  updateKinematics();
}

void FriPlant::updateKinematics() {
  core::forwardKinematics(sim_.model(), kin_, sim_.output().status.q);
  core::tipJacobian(sim_.model(), kin_, J_);
}

void FriPlant::step(double dt, const fri::JointArray& q_set) {
  for (int j = 0; j < fri::kNumJoints; ++j) input_.command.q(j) = q_set[static_cast<size_t>(j)];
  input_.command.has_torque = false;
  run(dt);
}

void FriPlant::stepImpedance(double dt, const fri::JointArray& q_set,
                             const fri::JointImpedance& impedance) {
  KITT_DEMAND(supportsImpedance());
  bool free = true;
  for (double k : impedance.stiffness) free = free && k == 0.0;
  for (int j = 0; j < fri::kNumJoints; ++j) {
    const auto k = static_cast<size_t>(j);
    input_.command.q(j) = q_set[k];
    input_.command.tau(j) = impedance.torque[k];
  }
  // Zero stiffness: the torque mode (gravity compensation plus the added torque); else the
  // stiff servo at the set-point (see the file comment).
  input_.command.has_torque = free;
  run(dt);
}

void FriPlant::run(double dt) {
  const int substeps =
      std::max(1, static_cast<int>(std::lround(dt / sim_.params().dt)));
  input_.has_command = true;
  for (int i = 0; i < substeps; ++i) {
    input_.command.utime = sim_.utime();
    sim_.step(input_);
    input_.num_pushes = 0;
    ++steps_;
  }
  updateKinematics();
}

void FriPlant::measure(fri::PlantMeasurement& out) const {
  const SimOutput& o = sim_.output();
  for (int j = 0; j < fri::kNumJoints; ++j) {
    const auto k = static_cast<size_t>(j);
    out.q[k] = o.status.q(j);
    out.tau[k] = o.status.tau(j);
    out.tau_ext[k] = o.status.tau_ext(j);
  }
  out.wrench = o.wrench_tip_W;
  out.X_tcp = o.X_WT;
  out.J = J_;
}

bool FriPlant::addPush(const Push& push) {
  if (input_.num_pushes >= kMaxPushes) return false;
  input_.pushes[static_cast<size_t>(input_.num_pushes)] = push;
  ++input_.num_pushes;
  return true;
}

}  // namespace kitt::sim
