#pragma once
// Test helpers: a tiny kinematic plant (the measured position is the last commanded one, the
// external torques are J_C^T f of an injected push) and straight-line primitives.

#include <cmath>
#include <random>
#include <string>

#include "kitt/core/kinematics.hpp"
#include "kitt/core/robot_state.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/teach_command_t.hpp"

namespace kitt::controller::testing {

/// A straight line from @p a to @p b with a quintic time profile, sampled at @p period.
inline kitt::primitive_t linePrimitive(const core::Vector3& a, const core::Vector3& b,
                                       double duration, const std::string& name = "ee",
                                       int version = 1, double period = 0.01) {
  kitt::primitive_t p{};
  p.name = name;
  p.version = version;
  p.dim = 3;
  p.sample_period = period;
  p.num_samples = static_cast<int32_t>(std::lround(duration / period)) + 1;
  p.generation_method = "test-line";
  for (int i = 0; i < p.num_samples; ++i) {
    const double u = std::min(1.0, i * period / duration);
    const double s = u * u * u * (10 - 15 * u + 6 * u * u);
    const double sd = 30 * u * u * (1 - u) * (1 - u) / duration;
    const core::Vector3 x = a + s * (b - a);
    const core::Vector3 v = sd * (b - a);
    p.position.push_back({x(0), x(1), x(2)});
    p.velocity.push_back({v(0), v(1), v(2)});
  }
  return p;
}

/// Measured = commanded (an ideal position-controlled arm), plus an external push.
class FakePlant {
 public:
  explicit FakePlant(const core::KinematicModel& model, const Eigen::VectorXd& q0)
      : model_(model), data_(model) {
    status_.resize(model.numJoints());
    status_.q = q0;
    status_.q_cmd = q0;
    status_.utime = 0;
  }

  /// Push with force f (N, world, on the robot) at the end of @p body (0: none).
  void push(int body, const core::Vector3& f) {
    body_ = body;
    f_ = f;
  }

  /// Sensor errors on tau_ext from now on: a constant @p bias (Nm, size n) and white Gaussian
  /// noise of standard deviation @p sigma (Nm), seeded.
  void sensorErrors(const core::JointVector& bias, double sigma, uint64_t seed = 1) {
    bias_ = bias;
    sigma_ = sigma;
    rng_.seed(seed);
  }

  /// The status to give the controller now.
  const core::RobotStatus& status() {
    status_.tau_ext.setZero(model_.numJoints());
    if (body_ > 0) {
      core::forwardKinematics(model_, data_, status_.q);
      core::pointPositionJacobian(model_, data_, body_, model_.bodyEndPoint(body_), J_);
      status_.tau_ext = J_.transpose() * f_;
    }
    if (bias_.size() == status_.tau_ext.size()) status_.tau_ext += bias_;
    if (sigma_ > 0.0) {
      for (int j = 0; j < status_.tau_ext.size(); ++j) status_.tau_ext(j) += sigma_ * normal_(rng_);
    }
    return status_;
  }

  /// While held, commands are ignored: the arm and the set-point stay (a driver's hold).
  void hold(bool on) { held_ = on; }

  /// Apply a position command and advance 1 ms.
  void apply(const core::JointCommand& command) {
    if (held_) {
      status_.qd.setZero(model_.numJoints());
    } else if (command.has_position) {
      status_.qd = (command.q - status_.q) / 1e-3;
      status_.q = command.q;
      status_.q_cmd = command.q;
    }
    status_.utime += 1000;
  }

  core::Vector3 point(int body) {
    core::forwardKinematics(model_, data_, status_.q);
    return core::pointPosition(data_, body, model_.bodyEndPoint(body));
  }
  core::Vector3 flange() {
    core::forwardKinematics(model_, data_, status_.q);
    return core::tipPose(model_, data_).translation();
  }

 private:
  const core::KinematicModel& model_;
  core::KinematicData data_;
  core::RobotStatus status_;
  core::Jacobian3 J_;
  int body_ = 0;
  core::Vector3 f_ = core::Vector3::Zero();
  bool held_ = false;
  core::JointVector bias_;
  double sigma_ = 0.0;
  std::mt19937_64 rng_{1};
  std::normal_distribution<double> normal_{0.0, 1.0};
};

inline kitt::teach_command_t command(int8_t type, int32_t sequence,
                                     const std::string& primitive = "") {
  kitt::teach_command_t c{};
  c.command = type;
  c.sequence = sequence;
  c.primitive = primitive;
  c.num_params = 0;
  return c;
}

inline kitt::teach_command_t setParams(int32_t sequence,
                                       std::initializer_list<std::pair<std::string, double>> p) {
  kitt::teach_command_t c = command(kitt::teach_command_t::SET_PARAMS, sequence);
  for (const auto& [name, value] : p) {
    c.param_names.push_back(name);
    c.param_values.push_back(value);
  }
  c.num_params = static_cast<int32_t>(c.param_names.size());
  return c;
}

}  // namespace kitt::controller::testing
