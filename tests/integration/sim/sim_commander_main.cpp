// sim_commander: a tiny commander process for the kitt-sim executable tests. Answers every
// LWR_STATUS with a position command (a smooth motion of every joint from 0.3 s on) echoing its
// utime, until simulated time --kill-at; keeps listening until a status of utime >= --until
// arrives or --idle-timeout of wall time passes without any. Prints key=value lines:
//   statuses, last_utime, max_error (|q(t) - q_cmd(t - 1 ms)| while answering), max_speed_late
//   (max |qd| over statuses after --late), holding, hold_events, misses, rejected, hash (FNV-1a
//   of every distinct status's bytes).
// Exit 0 when it received at least one status.

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "kitt/core/channels.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"

namespace {

struct Options {
  std::string url;
  double until = 1.0;
  double kill_at = 1e9;
  double late = 1e9;
  double idle_timeout = 5.0;
  bool answer = true;
};

const double kHome[7] = {0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0};

class Commander {
 public:
  Commander(lcm::LCM& lcm, const Options& o) : lcm_(lcm), o_(o) {
    lcm_.subscribe(kitt::channels::kLwrStatus, &Commander::onStatus, this);
    lcm_.subscribe(kitt::channels::kLwrFriState, &Commander::onFri, this);
  }

  void onStatus(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    kitt::lwr_status_t s;
    if (s.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    ++statuses;
    if (s.utime != last_utime) {
      const auto* b = static_cast<const uint8_t*>(rbuf->data);
      for (uint32_t i = 0; i < rbuf->data_size; ++i) hash = (hash ^ b[i]) * 1099511628211ULL;
    }
    const double t = static_cast<double>(s.utime) * 1e-6;
    if (have_prev_ && s.utime > 300000 && s.utime <= kill_us()) {
      for (size_t j = 0; j < 7; ++j) {
        max_error = std::max(max_error, std::abs(s.joint_position_measured[j] - prev_cmd_[j]));
      }
    }
    if (t >= o_.late) {
      for (size_t j = 0; j < 7; ++j) {
        max_speed_late = std::max(max_speed_late, std::abs(s.joint_velocity_estimated[j]));
      }
    }
    last_utime = s.utime;
    if (t >= o_.until) done = true;
    if (!o_.answer || t >= o_.kill_at) return;
    kitt::lwr_command_t c;
    c.utime = s.utime;
    c.num_joints = 7;
    c.joint_position.resize(7);
    for (size_t j = 0; j < 7; ++j) {
      const double a = t < 0.3 ? 0.0 : 1.0 - std::cos(2.0 * M_PI * 0.5 * (t - 0.3));
      c.joint_position[j] = kHome[j] + 0.2 * (1.0 - 0.1 * static_cast<double>(j)) * a;
    }
    c.num_torques = 0;
    lcm_.publish(kitt::channels::kLwrCommand, &c);
    prev_cmd_ = c.joint_position;
    have_prev_ = true;
  }

  void onFri(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    kitt::lwr_fri_state_t f;
    if (f.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    holding = f.holding;
    hold_events = f.hold_events;
    misses = f.miss_counter;
    rejected = f.commands_rejected;
  }

  int64_t kill_us() const { return static_cast<int64_t>(std::llround(o_.kill_at * 1e6)); }

  int64_t statuses = 0;
  int64_t last_utime = -1;
  double max_error = 0.0;
  double max_speed_late = 0.0;
  bool holding = false;
  int64_t hold_events = 0;
  int64_t misses = 0;
  int64_t rejected = 0;
  uint64_t hash = 1469598103934665603ULL;
  bool done = false;

 private:
  lcm::LCM& lcm_;
  Options o_;
  std::vector<double> prev_cmd_;
  bool have_prev_ = false;
};

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const char* v = argv[i + 1];
    if (k == "--url") o.url = v;
    else if (k == "--until") o.until = std::atof(v);
    else if (k == "--kill-at") o.kill_at = std::atof(v);
    else if (k == "--late") o.late = std::atof(v);
    else if (k == "--idle-timeout") o.idle_timeout = std::atof(v);
    else if (k == "--answer") o.answer = std::string(v) == "1";
    else {
      std::fprintf(stderr, "sim_commander: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  lcm::LCM lcm(o.url);
  if (!lcm.good()) return 3;
  Commander c(lcm, o);
  const int idle_ms = static_cast<int>(o.idle_timeout * 1000.0);
  while (!c.done) {
    if (lcm.handleTimeout(idle_ms) <= 0) break;
  }
  // Collect the last FRI state messages for at most 200 ms (the sim may still be publishing).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
  while (std::chrono::steady_clock::now() < deadline && lcm.handleTimeout(50) > 0) {
  }
  std::printf("statuses=%lld\nlast_utime=%lld\nmax_error=%.9g\nmax_speed_late=%.9g\nholding=%d\n"
              "hold_events=%lld\nmisses=%lld\nrejected=%lld\nhash=%llu\n",
              static_cast<long long>(c.statuses), static_cast<long long>(c.last_utime),
              c.max_error, c.max_speed_late, c.holding ? 1 : 0,
              static_cast<long long>(c.hold_events), static_cast<long long>(c.misses),
              static_cast<long long>(c.rejected), static_cast<unsigned long long>(c.hash));
  return c.statuses > 0 ? 0 : 1;
}
