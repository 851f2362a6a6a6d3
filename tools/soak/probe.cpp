#include "probe.hpp"

#include <lcm/lcm-cpp.hpp>

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <map>
#include <stdexcept>
#include <unordered_map>
#include <vector>

#include "kitt/core/channels.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt::soak {

namespace {

constexpr double kCycleUs = 1000.0;

// utime of an lwr_status_t / lwr_command_t without decoding: the int64 after the fingerprint.
bool readUtime(const lcm::ReceiveBuffer* rbuf, int64_t& utime) {
  if (rbuf->data_size < 16) return false;
  const auto* b = static_cast<const uint8_t*>(rbuf->data);
  uint64_t v = 0;
  for (int i = 8; i < 16; ++i) v = (v << 8) | b[i];
  utime = static_cast<int64_t>(v);
  return true;
}

// Writes a probe's result to path (none when empty). @throws std::runtime_error naming who.
void writeResult(const nlohmann::json& j, const std::string& path, const char* who) {
  if (path.empty()) return;
  std::ofstream out(path);
  out << j.dump(1) << "\n";
  if (!out) throw std::runtime_error(std::string(who) + ": cannot write " + path);
}

class Probe {
 public:
  explicit Probe(lcm::LCM& lcm) {
    lcm.subscribe(channels::kLwrStatus, &Probe::onStatus, this);
    lcm.subscribe(channels::kLwrCommand, &Probe::onCommand, this);
    lcm.subscribe(channels::kTtcStatus, &Probe::onTtc, this);
    lcm.subscribe(channels::kLwrFriState, &Probe::onFri, this);
    statuses_.reserve(200'000);
  }

  bool counting = false;  // statuses inside the window
  bool listening = true;  // commands (window + grace)
  int64_t status_count_all = 0;

  nlohmann::json result(double window_s) {
    std::vector<double> latency, period;
    int64_t matched = 0, missing = 0, late = 0, over_500 = 0;
    for (const auto& [utime, s] : statuses_) {
      if (s.command_recv < 0) {
        ++missing;
        continue;
      }
      ++matched;
      const double l = static_cast<double>(s.command_recv - s.status_recv);
      latency.push_back(l);
      if (l > kCycleUs) ++late;
      if (l > 500.0) ++over_500;
    }
    // Pacing and losses, in utime order.
    std::map<int64_t, int64_t> ordered;
    for (const auto& [utime, s] : statuses_) ordered[utime] = s.status_recv;
    int64_t lost = 0, prev_u = -1, prev_r = -1;
    for (const auto& [u, r] : ordered) {
      if (prev_u >= 0) {
        const int64_t steps = (u - prev_u) / 1000;
        if (steps > 1) lost += steps - 1;
        if (steps == 1) period.push_back(static_cast<double>(r - prev_r));
      }
      prev_u = u;
      prev_r = r;
    }
    nlohmann::json j;
    j["window_s"] = window_s;
    j["statuses"] = static_cast<int64_t>(statuses_.size());
    j["statuses_lost"] = lost;
    j["commands_matched"] = matched;
    j["commands_missing"] = missing;
    j["commands_later_than_1ms"] = late;
    j["commands_later_than_500us"] = over_500;
    j["status_to_command_us"] = distribution(latency);
    j["status_period_us"] = distribution(period);
    nlohmann::json ttc;
    ttc["messages"] = ttc_messages_;
    ttc["step_time_us"] = distribution(step_us_);
    ttc["overruns"] = ttc_last_.overruns - ttc_first_.overruns;
    ttc["overruns_total"] = ttc_last_.overruns;
    ttc["rejected_inputs"] = ttc_last_.rejected_inputs - ttc_first_.rejected_inputs;
    ttc["limited_steps"] = ttc_last_.limited_steps - ttc_first_.limited_steps;
    nlohmann::json modes = nlohmann::json::object();
    for (const auto& [m, n] : modes_) modes[std::to_string(m)] = n;
    ttc["steps_per_mode"] = modes;
    j["controller"] = ttc;
    nlohmann::json sim;
    sim["messages"] = fri_messages_;
    if (fri_messages_ > 0) {
      sim["commands_accepted"] = fri_last_.commands_accepted - fri_first_.commands_accepted;
      sim["commands_stale"] = fri_last_.commands_stale - fri_first_.commands_stale;
      sim["commands_rejected"] = fri_last_.commands_rejected - fri_first_.commands_rejected;
      sim["hold_events"] = fri_last_.hold_events - fri_first_.hold_events;
      sim["commands_clamped"] = fri_last_.commands_clamped - fri_first_.commands_clamped;
      sim["commands_step_limited"] =
          fri_last_.commands_step_limited - fri_first_.commands_step_limited;
    }
    j["sim"] = sim;
    return j;
  }

 private:
  struct Status {
    int64_t status_recv = -1;
    int64_t command_recv = -1;
  };

  void onStatus(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    ++status_count_all;
    int64_t u = 0;
    if (!counting || !readUtime(rbuf, u)) return;
    auto& s = statuses_[u];
    if (s.status_recv < 0) s.status_recv = rbuf->recv_utime;
  }

  void onCommand(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    int64_t u = 0;
    if (!listening || !readUtime(rbuf, u)) return;
    const auto it = statuses_.find(u);
    if (it != statuses_.end() && it->second.command_recv < 0) {
      it->second.command_recv = rbuf->recv_utime;
    }
  }

  void onTtc(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    if (!counting) return;
    kitt::ttc_status_t m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    if (ttc_messages_ == 0) ttc_first_ = Counters{m.overruns, m.rejected_inputs, m.limited_steps};
    ttc_last_ = Counters{m.overruns, m.rejected_inputs, m.limited_steps};
    ++ttc_messages_;
    ++modes_[m.mode];
    step_us_.push_back(static_cast<double>(m.step_time_ns) * 1e-3);
  }

  void onFri(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    if (!counting) return;
    kitt::lwr_fri_state_t m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    if (fri_messages_ == 0) fri_first_ = m;
    fri_last_ = m;
    ++fri_messages_;
  }

  struct Counters {
    int64_t overruns = 0, rejected_inputs = 0, limited_steps = 0;
  };
  std::unordered_map<int64_t, Status> statuses_;
  std::vector<double> step_us_;
  std::map<int, int64_t> modes_;
  int64_t ttc_messages_ = 0;
  Counters ttc_first_, ttc_last_;
  int64_t fri_messages_ = 0;
  kitt::lwr_fri_state_t fri_first_, fri_last_;
};

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

nlohmann::json distribution(std::vector<double>& v) {
  nlohmann::json j;
  j["count"] = static_cast<int64_t>(v.size());
  if (v.empty()) return j;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    const auto i = static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
    return v[std::min(i, v.size() - 1)];
  };
  j["median"] = at(0.5);
  j["p99"] = at(0.99);
  j["p999"] = at(0.999);
  j["max"] = v.back();
  return j;
}

int64_t realtimeUs() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
}

nlohmann::json runProbe(const ProbeOptions& options) {
  lcm::LCM lcm(options.lcm_url);
  if (!lcm.good()) throw std::runtime_error("probe: cannot open the LCM bus " + options.lcm_url);
  Probe probe(lcm);
  const auto start = std::chrono::steady_clock::now();
  if (options.window_start_us > 0) {
    // The window the soak set for both probes.
    for (int64_t left = options.window_start_us - realtimeUs(); left > 0;
         left = options.window_start_us - realtimeUs()) {
      lcm.handleTimeout(static_cast<int>(std::clamp<int64_t>(left / 1000, 1, 20)));
    }
  } else {
    while (probe.status_count_all == 0) {
      if (secondsSince(start) > 10.0) throw std::runtime_error("probe: no LWR_STATUS within 10 s");
      lcm.handleTimeout(50);
    }
  }
  probe.counting = true;
  const int64_t counted_before = probe.status_count_all;
  const auto t0 = std::chrono::steady_clock::now();
  while (secondsSince(t0) < options.duration_s) lcm.handleTimeout(20);
  probe.counting = false;
  const double window = secondsSince(t0);
  if (probe.status_count_all == counted_before) {
    throw std::runtime_error("probe: no LWR_STATUS in the window");
  }
  const auto grace = std::chrono::steady_clock::now();
  while (secondsSince(grace) < 0.1) lcm.handleTimeout(10);
  probe.listening = false;
  nlohmann::json j = probe.result(window);
  writeResult(j, options.out_path, "probe");
  return j;
}

nlohmann::json runTimerProbe(const ProbeOptions& options) {
  constexpr long kPeriodNs = 1'000'000;
  std::vector<double> latency;
  latency.reserve(static_cast<size_t>(options.duration_s * 1000.0) + 1);
  if (options.window_start_us > 0) {
    timespec at{};
    at.tv_sec = options.window_start_us / 1'000'000;
    at.tv_nsec = (options.window_start_us % 1'000'000) * 1000;
    while (::clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &at, nullptr) == EINTR) {
    }
  }
  timespec next{};
  ::clock_gettime(CLOCK_MONOTONIC, &next);
  const timespec t0 = next;
  const auto elapsed_s = [&t0](const timespec& t) {
    return static_cast<double>(t.tv_sec - t0.tv_sec) +
           static_cast<double>(t.tv_nsec - t0.tv_nsec) * 1e-9;
  };
  int64_t resyncs = 0;
  auto advance = [](timespec& t, long ns) {
    t.tv_nsec += ns;
    while (t.tv_nsec >= 1'000'000'000) {
      t.tv_nsec -= 1'000'000'000;
      ++t.tv_sec;
    }
  };
  advance(next, kPeriodNs);
  // Over the window (a resync drops cycles, as the loop would: fewer samples, same seconds).
  while (elapsed_s(next) <= options.duration_s) {
    while (::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr) == EINTR) {
    }
    timespec now{};
    ::clock_gettime(CLOCK_MONOTONIC, &now);
    const double late_ns = static_cast<double>(now.tv_sec - next.tv_sec) * 1e9 +
                           static_cast<double>(now.tv_nsec - next.tv_nsec);
    latency.push_back(late_ns / 1e3);
    advance(next, kPeriodNs);
    // A wake-up more than a period late: the next deadlines are taken from now (as a 1 kHz loop
    // that drops cycles would), not caught up in a burst.
    if (late_ns > static_cast<double>(kPeriodNs)) {
      next = now;
      advance(next, kPeriodNs);
      ++resyncs;
    }
  }
  int64_t over_100 = 0, over_250 = 0, over_500 = 0, over_1000 = 0;
  for (double l : latency) {
    over_100 += l > 100.0;
    over_250 += l > 250.0;
    over_500 += l > 500.0;
    over_1000 += l > 1000.0;
  }
  nlohmann::json j;
  j["what"] = "wake-up latency of a 1 ms clock_nanosleep(TIMER_ABSTIME) loop, CLOCK_MONOTONIC";
  j["wakeup_latency_us"] = distribution(latency);
  j["over_100us"] = over_100;
  j["over_250us"] = over_250;
  j["over_500us"] = over_500;
  j["over_1000us"] = over_1000;
  j["resyncs"] = resyncs;
  j["window_s"] = options.duration_s;
  writeResult(j, options.out_path, "timer probe");
  return j;
}

}  // namespace kitt::soak
