#include "kitt/sim/sensing.hpp"

#include <cmath>
#include <sstream>

#include "kitt/core/check.hpp"

namespace kitt::sim {

namespace {

using core::ConfigError;

// Separate streams of one seed: the arm's perturbation does not shift the noise sequence.
constexpr uint64_t kArmStream = 0x9e3779b97f4a7c15ULL;
constexpr uint64_t kNoiseStream = 0x632be59bd9b4e019ULL;

void require(bool ok, const std::string& source, const std::string& field, double value,
             const std::string& limit) {
  if (!ok) {
    std::ostringstream os;
    os << source << ": sensing." << field << " = " << value << ": expected " << limit;
    throw ConfigError(os.str());
  }
}

}  // namespace

bool SensingParams::ideal() const {
  return torque_bias == 0.0 && torque_noise == 0.0 && payload_mass == 0.0 &&
         inertia_error == 0.0 && cycle_jitter == 0.0 && hand.grip_along == 0.0 &&
         hand.tremor == 0.0 && hand.reaction_delay == 0.0;
}

std::string SensingParams::describe() const {
  if (ideal()) return "ideal";
  std::ostringstream os;
  os << preset << " (seed " << seed << ", tau_ext bias +-" << torque_bias << " Nm, noise "
     << torque_noise << " Nm, payload " << payload_mass << " kg, inertia +-"
     << inertia_error * 100.0 << " %, jitter +-" << cycle_jitter * 1e6 << " us, grip "
     << hand.grip_along << " along, tremor " << hand.tremor << " N at " << hand.tremor_hz
     << " Hz, reaction " << hand.reaction_delay << " s)";
  return os.str();
}

SensingParams idealSensing() { return SensingParams{}; }

SensingParams realisticSensing() {
  SensingParams s;
  s.preset = "realistic";
  s.seed = 1;
  s.torque_bias = 0.4;
  s.torque_noise = 0.05;
  s.payload_mass = 0.1;
  s.payload_com = core::Vector3(0.0, 0.0, 0.05);
  s.inertia_error = 0.02;
  s.cycle_jitter = 50e-6;
  s.hand.grip_along = 0.3;
  s.hand.tremor = 0.5;
  s.hand.tremor_hz = 9.0;
  s.hand.reaction_delay = 0.15;
  return s;
}

SensingParams sensingPreset(const std::string& name, const std::string& field) {
  if (name == "ideal") return idealSensing();
  if (name == "realistic") return realisticSensing();
  throw ConfigError(field + ": '" + name + "': expected 'ideal' or 'realistic'");
}

void validateSensing(const SensingParams& s, double dt, const std::string& source) {
  require(std::isfinite(s.torque_bias) && s.torque_bias >= 0.0 && s.torque_bias <= 10.0, source,
          "torque_bias", s.torque_bias, "in [0, 10] Nm");
  require(std::isfinite(s.torque_noise) && s.torque_noise >= 0.0 && s.torque_noise <= 5.0, source,
          "torque_noise", s.torque_noise, "in [0, 5] Nm");
  require(std::isfinite(s.payload_mass) && s.payload_mass >= 0.0 && s.payload_mass <= 20.0,
          source, "payload.mass", s.payload_mass, "in [0, 20] kg");
  require(s.payload_com.allFinite() && s.payload_com.norm() <= 1.0, source, "payload.com",
          s.payload_com.norm(), "finite, within 1 m of the flange");
  require(std::isfinite(s.inertia_error) && s.inertia_error >= 0.0 && s.inertia_error < 0.5,
          source, "inertia_error", s.inertia_error, "in [0, 0.5)");
  require(std::isfinite(s.cycle_jitter) && s.cycle_jitter >= 0.0 && s.cycle_jitter < dt / 2.0,
          source, "cycle_jitter", s.cycle_jitter, "in [0, dt/2) s");
  require(std::isfinite(s.hand.grip_along) && s.hand.grip_along >= 0.0 &&
              s.hand.grip_along <= 1.0,
          source, "hand.grip_along", s.hand.grip_along, "in [0, 1] (fraction of the link)");
  require(std::isfinite(s.hand.tremor) && s.hand.tremor >= 0.0 && s.hand.tremor <= 20.0, source,
          "hand.tremor", s.hand.tremor, "in [0, 20] N");
  require(std::isfinite(s.hand.tremor_hz) && s.hand.tremor_hz >= 1.0 && s.hand.tremor_hz <= 30.0,
          source, "hand.tremor_hz", s.hand.tremor_hz, "in [1, 30] Hz");
  require(std::isfinite(s.hand.reaction_delay) && s.hand.reaction_delay >= 0.0 &&
              s.hand.reaction_delay <= 1.0,
          source, "hand.reaction_delay", s.hand.reaction_delay, "in [0, 1] s");
}

core::KinematicModel physicalArm(const core::KinematicModel& model, const SensingParams& s) {
  core::KinematicModel arm = model;
  const int n = model.numJoints();
  if (s.inertia_error > 0.0) {
    std::mt19937_64 rng(s.seed ^ kArmStream);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int b = 1; b <= n; ++b) {
      const double scale = 1.0 + s.inertia_error * u(rng);
      core::BodyInertial in = arm.bodyInertial(b);
      in.mass *= scale;
      in.I_Bcom_B *= scale;
      arm = arm.withBodyInertial(b, in);
    }
  }
  if (s.payload_mass > 0.0) {
    // The payload as a small solid sphere (radius 3 cm) at its centre of mass, given in the tip
    // link's frame and placed on the tip body through that link's pose in it.
    core::BodyInertial load;
    load.mass = s.payload_mass;
    load.com_B = s.payload_com;
    load.I_Bcom_B = core::Matrix3::Identity() * (0.4 * s.payload_mass * 0.03 * 0.03);
    const core::LinkFrame& tip = model.link(model.tipLink());
    arm = arm.withBodyInertial(tip.body,
                               core::lumpInertials(arm.bodyInertial(tip.body), load, tip.X_BL));
  }
  return arm;
}

SensingNoise::SensingNoise(const SensingParams& sensing, int num_joints)
    : params_(sensing), rng_(sensing.seed ^ kNoiseStream) {
  bias_.setZero(num_joints);
  for (int j = 0; j < num_joints; ++j) bias_(j) = params_.torque_bias * uniform_(rng_);
  for (int a = 0; a < 3; ++a) {
    tremor_hz_(a) = params_.hand.tremor_hz * (1.0 + 0.1 * uniform_(rng_));
    tremor_phase_(a) = M_PI * uniform_(rng_);
  }
}

void SensingNoise::corruptTorques(core::JointVector& tau_ext) {
  KITT_DEMAND(tau_ext.size() == bias_.size());
  if (params_.torque_bias > 0.0) tau_ext += bias_;
  if (params_.torque_noise > 0.0) {
    for (int j = 0; j < tau_ext.size(); ++j) tau_ext(j) += params_.torque_noise * normal_(rng_);
  }
}

int64_t SensingNoise::cycleUs(int64_t dt_us) {
  if (params_.cycle_jitter <= 0.0) return dt_us;
  const int64_t d = dt_us + std::llround(params_.cycle_jitter * 1e6 * uniform_(rng_));
  return d < 1 ? 1 : d;
}

core::Vector3 SensingNoise::tremor(double t) const {
  if (params_.hand.tremor <= 0.0) return core::Vector3::Zero();
  core::Vector3 f;
  for (int a = 0; a < 3; ++a) {
    f(a) = params_.hand.tremor * std::sin(2.0 * M_PI * tremor_hz_(a) * t + tremor_phase_(a));
  }
  return f;
}

}  // namespace kitt::sim
