#include "kitt/sim/simulator.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include "kitt/core/check.hpp"
#include "kitt/sim/reduced_arm.hpp"

namespace kitt::sim {

namespace {

using core::ConfigError;
using core::JointVector;
using core::Vector3;

using core::idx;

void require(bool ok, const std::string& field, double value, const std::string& limit) {
  if (!ok) {
    throw ConfigError("simulator parameter " + field + " = " + std::to_string(value) +
                      ": expected " + limit);
  }
}

bool allFinite(const JointVector& v) { return v.allFinite(); }

}  // namespace

const char* toString(Engine engine) {
  switch (engine) {
    case Engine::kReduced: return "reduced";
    case Engine::kOde: return "ode";
  }
  return "unknown";
}

const char* toString(ControlMode mode) {
  switch (mode) {
    case ControlMode::kPosition: return "position";
    case ControlMode::kTorque: return "torque";
  }
  return "unknown";
}

Simulator::Simulator(const core::KinematicModel& model, const JointVector& q_start,
                     const SimParams& params, const Scenario& scenario)
    : model_(model),
      params_(params),
      scenario_(scenario),
      arm_model_(model),
      n_(model.numJoints()),
      noise_(scenario.sensing, model.numJoints()),
      obs_dyn_(model_) {
  const SimParams& p = params_;
  require(p.dt > 0.0 && p.dt <= 0.1, "dt", p.dt, "in (0, 0.1] s");
  require(std::abs(p.dt * 1e6 - std::round(p.dt * 1e6)) < 1e-6, "dt", p.dt,
          "a whole number of microseconds");
  require(p.start_guard >= 0.0, "start_guard", p.start_guard, ">= 0 s");
  require(p.stale_timeout > 0.0, "stale_timeout", p.stale_timeout, "> 0 s");
  require(p.observer_gain > 0.0 && p.observer_gain * p.dt < 2.0, "observer_gain",
          p.observer_gain, "> 0 and < 2/dt (explicit Euler stability)");
  require(p.velocity_filter_hz >= 0.0, "velocity_filter_hz", p.velocity_filter_hz, ">= 0 Hz");
  require(p.torque_mode_damping >= 0.0, "torque_mode_damping", p.torque_mode_damping,
          ">= 0 Nm s/rad");
  require(p.link_radius >= 0.0, "link_radius", p.link_radius, ">= 0 m");
  validateScenario(scenario_, model_);
  validateSensing(scenario_.sensing, p.dt, scenario_.source);

  dt_us_ = std::llround(p.dt * 1e6);
  dt_ = p.dt;
  arm_model_ = kitt::sim::physicalArm(model_, scenario_.sensing);
  if (p.engine == Engine::kOde) {
    arm_ = std::make_unique<OdeArm>(arm_model_, q_start, p.ode);
  } else {
    arm_ = std::make_unique<ReducedArm>(arm_model_, q_start, p.ode);
  }
  human_.reset(scenario_);
  out_.gripper.part_W = scenario_.part.position;
  // The hand grips grip_along of the link's segment nearer its joint (the body frame's origin)
  // than the scenario's point, and steers the scenario's point (the tool, the elbow) from
  // there; it has perceived the start pose for as long as it can remember.
  const HandRealism& hand = scenario_.sensing.hand;
  const size_t delay_steps = static_cast<size_t>(std::llround(hand.reaction_delay / p.dt));
  for (const Interaction& it : scenario_.interactions) {
    const Vector3 p_BP = it.p_BP - hand.grip_along * model_.bodyEndPoint(it.body);
    grip_p_BP_.push_back(p_BP);
    seen_p_.emplace_back(delay_steps + 1, arm_->pointPosition(it.body, it.p_BP));
    seen_v_.emplace_back(delay_steps + 1, Vector3::Zero());
  }
  obs_params_.gain = p.observer_gain;
  obs_params_.gravity_W = p.ode.gravity_W;

  q_start_ = q_start;
  q_target_ = q_start;
  q_cmd_pub_ = q_start;
  q_prev_ = q_start;
  tau_cmd_.setZero(n_);
  qd_raw_.setZero(n_);
  qd_filt_.setZero(n_);
  tau_fb_.setZero(n_);
  act_.reset(n_);
  J_.setZero(6, n_);
  Jv_.setZero(3, n_);

  core::updateDynamics(model_, obs_dyn_, q_start);
  core::gravityTorques(model_, obs_dyn_, p.ode.gravity_W, g_);

  out_.status.resize(n_);
  out_.status.utime = 0;
  out_.status.q = q_start;
  out_.status.q_cmd = q_start;
  out_.status.q_ipo = q_start;
  out_.status.tau = g_;  // at rest the joints carry the gravity torques
  out_.tau_ext_true.setZero(n_);
  out_.qd_true.setZero(n_);
  out_.holding = true;
  core::momentumObserverStep(model_, obs_dyn_, obs_params_, obs_, q_start, qd_raw_, g_, p.dt);
  out_.X_WT = core::tipPose(model_, obs_dyn_.kin);
}

Simulator::~Simulator() = default;

bool Simulator::makePush(const std::string& link, const Vector3& p_LP, const Vector3& f_W,
                         double duration, Push& out) const {
  const int l = model_.findLink(link);
  if (l < 0 || model_.link(l).body < 1 || !p_LP.allFinite() || !f_W.allFinite() ||
      !std::isfinite(duration) || !(duration > 0.0)) {
    return false;
  }
  out.body = model_.link(l).body;
  out.p_BP = model_.link(l).X_BL * p_LP;
  out.f_W = f_W;
  out.duration = duration;
  return true;
}

double Simulator::linkObstacleDistance(int body, int obstacle) const {
  KITT_DEMAND(body >= 1 && body <= n_);
  KITT_DEMAND(obstacle >= 0 && obstacle < static_cast<int>(scenario_.obstacles.size()));
  const core::KinematicData& kin = obs_dyn_.kin;
  const Vector3 a = kin.p_WJ[idx(body - 1)];
  const Vector3 b = kin.X_WB[idx(body)] * model_.bodyEndPoint(body);
  return capsuleObstacleDistance(a, b, params_.link_radius, scenario_.obstacles[idx(obstacle)]);
}

const SimOutput& Simulator::step(const SimInput& in) {
  if (!out_.healthy) {
    // A non-finite world cannot be stepped again (ODE aborts on NaN quaternions): freeze.
    out_.counters.rejected += in.has_command ? 1 : 0;
    return out_;
  }
  // obs_dyn_ holds the dynamics of the current configuration (computed by the observer at the
  // end of the previous step, or by the constructor); torque mode needs g(q) for its clamp and
  // its gravity compensation.
  if (params_.mode == ControlMode::kTorque) {
    core::gravityTorques(model_, obs_dyn_, params_.ode.gravity_W, g_);
  }
  const int64_t cycle_us = noise_.cycleUs(dt_us_);
  dt_ = static_cast<double>(cycle_us) * 1e-6;
  processCommand(in);
  for (int i = 0; i < in.num_pushes && i < kMaxPushes; ++i) {
    const Push& p = in.pushes[idx(i)];
    if (p.body < 1 || p.body > n_ || !p.p_BP.allFinite() || !p.f_W.allFinite() ||
        !(p.duration > 0.0)) {
      ++out_.counters.pushes_rejected;
      continue;
    }
    if (num_active_pushes_ >= kMaxPushes) {
      ++out_.counters.pushes_dropped;
      continue;
    }
    pushes_[idx(num_active_pushes_)] = p;
    push_left_[idx(num_active_pushes_)] = std::max(1.0, std::round(p.duration / params_.dt));
    ++num_active_pushes_;
  }
  actuate();
  applyForces();
  arm_->step(act_, dt_);
  if (!arm_->finite()) {
    out_.healthy = false;
    return out_;
  }
  measure();
  return out_;
}

void Simulator::processCommand(const SimInput& in) {
  SafetyCounters& c = out_.counters;
  c.rejected += in.rejected;
  c.stale += in.stale;
  if (in.missed) ++c.misses;
  const int64_t t_us = out_.status.utime;
  const JointVector& q = arm_->angles();
  CommandOutcome outcome = CommandOutcome::kNone;

  if (in.has_command) {
    const core::JointCommand& cmd = in.command;
    const bool pos_ok = cmd.has_position && cmd.q.size() == n_ && allFinite(cmd.q);
    const bool tau_ok = cmd.has_torque && cmd.tau.size() == n_ && allFinite(cmd.tau);
    const bool extra_bad = (cmd.has_position && !pos_ok) || (cmd.has_torque && !tau_ok);
    // Torque mode takes torque commands and also position-only ones: the latter are tracked by
    // the stiff servo, as an LWR in joint impedance control at full stiffness (a controller
    // that alternates position control and a torque-level comparison controller needs both).
    const bool ok = !extra_bad && (params_.mode == ControlMode::kPosition
                                       ? pos_ok
                                       : tau_ok || (pos_ok && !cmd.has_torque));
    const int64_t guard_us = std::llround(params_.start_guard * 1e6);
    const int64_t stale_us = std::llround(params_.stale_timeout * 1e6);
    if (!ok) {
      outcome = CommandOutcome::kRejected;
      ++c.rejected;
    } else if (t_us < guard_us) {
      outcome = CommandOutcome::kGuarded;
      ++c.guarded;
    } else if (cmd.utime > t_us || t_us - cmd.utime > stale_us) {
      outcome = CommandOutcome::kStale;
      ++c.stale;
    } else {
      bool clamped = false;
      bool step_limited = false;
      const bool servo = params_.mode == ControlMode::kPosition || !cmd.has_torque;
      if (servo && !servo_cmd_ && params_.mode == ControlMode::kTorque) {
        // From torque commands to the servo: the servo starts where the arm is.
        q_target_ = q;
        tau_cmd_.setZero(n_);
      }
      servo_cmd_ = servo;
      if (servo) {
        // Clamp to the position limits, then limit the change per cycle to v_max dt from the
        // position the servo tracked last (the driver's velocity limit).
        for (int j = 0; j < n_; ++j) {
          const core::JointLimits& l = model_.jointLimits(j);
          const double v = std::clamp(cmd.q(j), l.lower, l.upper);
          if (v != cmd.q(j)) clamped = true;
          const double step_max = l.velocity * dt_;
          const double w = std::clamp(v, q_target_(j) - step_max, q_target_(j) + step_max);
          if (w != v) step_limited = true;
          q_target_(j) = w;
        }
        q_cmd_pub_ = q_target_;
      } else {
        for (int j = 0; j < n_; ++j) {
          const double e = model_.jointLimits(j).effort;
          const double v = std::clamp(cmd.tau(j), -e - g_(j), e - g_(j));
          if (v != cmd.tau(j)) clamped = true;
          tau_cmd_(j) = v;
        }
        if (cmd.has_position) {
          for (int j = 0; j < n_; ++j) {
            const core::JointLimits& l = model_.jointLimits(j);
            q_cmd_pub_(j) = std::clamp(cmd.q(j), l.lower, l.upper);
          }
        } else {
          q_cmd_pub_ = q;
        }
      }
      ++c.accepted;
      if (clamped) ++c.clamped;
      if (step_limited) ++c.step_limited;
      outcome = clamped || step_limited ? CommandOutcome::kClamped : CommandOutcome::kAccepted;
      commanded_ = true;
      last_accept_us_ = t_us;
    }
  }

  const int64_t stale_us = std::llround(params_.stale_timeout * 1e6);
  if (commanded_ && t_us - last_accept_us_ > stale_us) {
    // Commands stopped: hold. Position commands leave the last applied position held; torque
    // commands freeze the arm where it is now.
    commanded_ = false;
    ++c.hold_events;
    if (params_.mode == ControlMode::kTorque && !servo_cmd_) q_target_ = q;
    q_cmd_pub_ = q_target_;
  }
  out_.holding = !commanded_;
  out_.command = outcome;
}

void Simulator::actuate() {
  const JointVector& q = arm_->angles();
  act_.reset(n_);
  const bool servo = out_.holding || params_.mode == ControlMode::kPosition || servo_cmd_;
  if (servo) {
    // Stiff position servo: ODE's motor row is a velocity constraint, so a target rate of
    // (q_target - q)/dt bounded by the velocity limit, with the torque bounded by the effort
    // limit, reaches the target in one step whenever the limits allow (reference note 2.4).
    for (int j = 0; j < n_; ++j) {
      const core::JointLimits& l = model_.jointLimits(j);
      act_.motor_velocity(j) = std::clamp((q_target_(j) - q(j)) / dt_, -l.velocity, l.velocity);
      act_.motor_max_torque(j) = l.effort;
    }
  } else {
    // Joint impedance with zero stiffness: gravity compensation from the same model plus the
    // commanded torque; optional damping as an implicit damper in the motor row.
    for (int j = 0; j < n_; ++j) act_.added_torque(j) = g_(j) + tau_cmd_(j);
    if (params_.torque_mode_damping > 0.0) {
      for (int j = 0; j < n_; ++j) {
        act_.motor_velocity(j) = 0.0;
        act_.motor_max_torque(j) = model_.jointLimits(j).effort;
        act_.motor_cfm(j) = 1.0 / params_.torque_mode_damping;
      }
    }
  }
}

void Simulator::applyForces() {
  // obs_dyn_.kin holds the kinematics of the configuration at the start of this step.
  JointVector& tau_true = out_.tau_ext_true;
  tau_true.setZero(n_);
  int kept = 0;
  for (int i = 0; i < num_active_pushes_; ++i) {
    const Push& p = pushes_[idx(i)];
    arm_->addForce(p.body, p.p_BP, p.f_W);
    core::pointPositionJacobian(model_, obs_dyn_.kin, p.body, p.p_BP, Jv_);
    tau_true.noalias() += Jv_.transpose() * p.f_W;
    push_left_[idx(i)] -= 1.0;
    if (push_left_[idx(i)] > 0.5) {
      pushes_[idx(kept)] = p;
      push_left_[idx(kept)] = push_left_[idx(i)];
      ++kept;
    }
  }
  num_active_pushes_ = kept;

  HumanOutput& h = out_.human;
  h.active = false;
  h.interaction = -1;
  h.force_W.setZero();
  h.completed = 0;
  const double t = static_cast<double>(out_.status.utime) * 1e-6;
  armInteractions(scenario_, human_, t);
  const size_t ring = seen_p_.empty() ? 1 : seen_p_.front().size();
  const size_t head = static_cast<size_t>(seen_head_);
  for (int k = 0; k < static_cast<int>(scenario_.interactions.size()); ++k) {
    const Interaction& it = scenario_.interactions[idx(k)];
    InteractionState& st = human_.states[idx(k)];
    if (st.phase == InteractionPhase::kDone) {
      ++h.completed;
      continue;
    }
    // The human steers the scenario's point P (its targets and start conditions are about P)
    // and holds the link at the grip point G, where its force acts and its tissue damps. Its
    // decisions use P as perceived reaction_delay ago (the ring's oldest sample).
    const Vector3& p_BG = grip_p_BP_[idx(k)];
    const Vector3 p_W = arm_->pointPosition(it.body, it.p_BP);
    const Vector3 v_W = arm_->pointVelocity(it.body, it.p_BP);
    const Vector3 v_grip_W = p_BG == it.p_BP ? v_W : arm_->pointVelocity(it.body, p_BG);
    seen_p_[idx(k)][head] = p_W;
    seen_v_[idx(k)][head] = v_W;
    const size_t then = (head + 1) % ring;
    Vector3 target_W;
    Vector3 f = humanStep(scenario_, k, st, t, dt_, p_W, v_grip_W, seen_p_[idx(k)][then],
                          seen_v_[idx(k)][then], target_W);
    if (st.phase == InteractionPhase::kDone) {
      ++h.completed;
      continue;
    }
    if (st.phase != InteractionPhase::kActive) continue;
    f += noise_.tremor(t);
    arm_->addForce(it.body, p_BG, f);
    core::pointPositionJacobian(model_, obs_dyn_.kin, it.body, p_BG, Jv_);
    tau_true.noalias() += Jv_.transpose() * f;
    if (!h.active) {
      h.active = true;
      h.interaction = k;
      h.body = it.body;
      h.point_W = p_BG == it.p_BP ? p_W : arm_->pointPosition(it.body, p_BG);
      h.target_W = target_W;
      h.force_W = f;
      h.force_limit = st.force_limit;
    }
  }
  seen_head_ = static_cast<int>((head + 1) % ring);
}

void Simulator::measure() {
  const JointVector& q = arm_->angles();
  const double dt = dt_;
  qd_raw_ = (q - q_prev_) / dt;
  q_prev_ = q;
  if (params_.velocity_filter_hz > 0.0) {
    const double alpha = 1.0 - std::exp(-2.0 * M_PI * params_.velocity_filter_hz * dt);
    qd_filt_ += alpha * (qd_raw_ - qd_filt_);
  } else {
    qd_filt_ = qd_raw_;
  }
  arm_->feedbackTorques(tau_fb_);
  arm_->rates(out_.qd_true);

  core::RobotStatus& s = out_.status;
  s.utime += std::llround(dt * 1e6);
  s.q = q;
  s.qd = qd_filt_;
  // Measured torque: what the joint transmits = constraint (motor, stop) torque + the torque
  // added about the hinge (gravity compensation and command in torque mode).
  s.tau = tau_fb_ + act_.added_torque;
  const bool torque_active = params_.mode == ControlMode::kTorque && !out_.holding && !servo_cmd_;
  if (torque_active) {
    s.tau_cmd = tau_cmd_;
  } else {
    s.tau_cmd.setZero(n_);
    q_cmd_pub_ = q_target_;
  }
  s.q_cmd = q_cmd_pub_;
  s.q_ipo = q_start_;

  // The observer sees only what the robot would publish: the measured positions (through their
  // finite difference) and the measured joint torques.
  core::momentumObserverStep(model_, obs_dyn_, obs_params_, obs_, q, qd_raw_, s.tau, dt);
  s.tau_ext = obs_.residual;
  // The estimate as a KRC would publish it: its bias and noise (sensing block; none if ideal).
  noise_.corruptTorques(s.tau_ext);

  out_.X_WT = core::tipPose(model_, obs_dyn_.kin);
  core::tipJacobian(model_, obs_dyn_.kin, J_);
  out_.wrench_tip_W = core::wrenchFromJointTorques(J_, s.tau_ext);
  if (out_.gripper.part_held) out_.gripper.part_W = out_.X_WT * p_TPart_;
}

void Simulator::setGripper(bool closed) {
  GripperOutput& g = out_.gripper;
  if (g.closed == closed) return;
  g.closed = closed;
  if (!scenario_.part.present) return;
  if (closed) {
    if ((g.part_W - out_.X_WT.translation()).norm() <= scenario_.part.radius) {
      g.part_held = true;
      p_TPart_ = out_.X_WT.inverse() * g.part_W;
    } else {
      ++g.missed_grasps;
    }
  } else if (g.part_held) {
    g.part_held = false;
    ++g.parts_placed;
    g.last_placed_W = g.part_W;
    g.part_W = scenario_.part.position;  // the feeder's next part
  }
}

int Simulator::cue(const std::string& name) {
  return cueInteractions(scenario_, human_, name, static_cast<double>(out_.status.utime) * 1e-6);
}

}  // namespace kitt::sim
