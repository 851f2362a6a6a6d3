#pragma once
// A tiny test commander: answers every LWR_STATUS with an LWR_COMMAND that echoes its utime,
// commanding positions from a trajectory function (position mode) or torques (torque mode).
// Records every status it receives (decoded and as raw bytes) and can stop answering ("killed").

#include <cstdint>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "kitt/core/channels.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/sim_push_t.hpp"

namespace kitt::sim::testing {

class Commander {
 public:
  /// q(t): commanded joint positions for simulated time t (s).
  using Trajectory = std::function<std::vector<double>(double t, const kitt::lwr_status_t&)>;

  Commander(lcm::LCM& lcm, Trajectory trajectory, bool torque_mode = false)
      : lcm_(lcm), trajectory_(std::move(trajectory)), torque_mode_(torque_mode) {
    sub_ = lcm_.subscribe(channels::kLwrStatus, &Commander::onStatus, this);
  }
  ~Commander() { lcm_.unsubscribe(sub_); }
  Commander(const Commander&) = delete;
  Commander& operator=(const Commander&) = delete;

  /// Stop answering (as if the process died).
  void kill() { alive_ = false; }
  /// Answer only from the n-th status on (a commander that starts late).
  void ignoreFirst(int n) { ignore_ = n; }
  /// Publish a push when the status of simulated time utime_us arrives.
  void pushAt(int64_t utime_us, const kitt::sim_push_t& push) {
    push_utime_ = utime_us;
    push_ = push;
  }

  std::vector<kitt::lwr_status_t> statuses;
  std::vector<std::vector<uint8_t>> raw;
  std::vector<std::vector<double>> commanded;  // command answering statuses[i]
  int answered = 0;

 private:
  void onStatus(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
    kitt::lwr_status_t s;
    if (s.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    const auto* bytes = static_cast<const uint8_t*>(rbuf->data);
    raw.emplace_back(bytes, bytes + rbuf->data_size);
    statuses.push_back(s);
    const double t = static_cast<double>(s.utime) * 1e-6;
    std::vector<double> q = trajectory_(t, s);
    commanded.push_back(q);
    if (!alive_ || ignore_-- > 0) return;
    if (s.utime == push_utime_) lcm_.publish(channels::kSimPush, &push_);
    kitt::lwr_command_t c;
    c.utime = s.utime;
    if (torque_mode_) {
      c.num_joints = 0;
      c.num_torques = static_cast<int32_t>(q.size());
      c.joint_torque = q;
    } else {
      c.num_joints = static_cast<int32_t>(q.size());
      c.joint_position = q;
      c.num_torques = 0;
    }
    lcm_.publish(channels::kLwrCommand, &c);
    ++answered;
  }

  lcm::LCM& lcm_;
  Trajectory trajectory_;
  bool torque_mode_ = false;
  bool alive_ = true;
  int ignore_ = 0;
  int64_t push_utime_ = -1;
  kitt::sim_push_t push_;
  lcm::Subscription* sub_ = nullptr;
};

}  // namespace kitt::sim::testing
