#pragma once
/// @file
/// The soak's passive observer: a process that only listens on the bus and measures the
/// real-time loop from outside.
///
/// Latency of a command = kernel receive time of LWR_COMMAND with utime u minus kernel receive
/// time of LWR_STATUS with utime u, both on the probe's own socket (LCM stamps each datagram
/// with SO_TIMESTAMP, CLOCK_REALTIME, 1 us resolution), so the probe's own scheduling does not
/// enter the numbers. A status is counted when it arrives inside the window; its command may
/// arrive up to 100 ms after the window ends. Commands later than the 1 ms cycle are those with a
/// latency > 1000 us; a status without any command is counted as missing (not as late).
///
/// Also recorded: status inter-arrival times (the sim's pacing), statuses lost (gaps in the
/// status utime sequence), TTC_STATUS step_time_ns and the counter deltas overruns,
/// rejected_inputs, limited_steps, and the sim's command counters from LWR_FRI_STATE.

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace kitt::soak {

struct ProbeOptions {
  std::string lcm_url;
  double duration_s = 10.0;  ///< measurement window, wall-clock seconds
  std::string out_path;      ///< JSON result
  /// Start of the window, CLOCK_REALTIME in us; the soak gives both probes the same one, so
  /// that the loop's latency and the platform's timer floor are measured over the same seconds.
  /// 0: the probe's window starts at its first status, the timer probe's at once.
  int64_t window_start_us = 0;
};

/// Runs the probe; returns the result (also written to out_path). @throws std::runtime_error when
/// the bus cannot be opened or no status arrives within 10 s.
nlohmann::json runProbe(const ProbeOptions& options);

/// The platform's own scheduling latency over the same window: a 1 kHz absolute-deadline sleep
/// loop (run under the soak's real-time priority, like kitt-sim and kitt-controller), recording
/// how late each wake-up is (cyclictest's measurement). The soak's latency contains two such
/// wake-ups (controller on the status, sim on the command), so this bounds what any process
/// design can reach on the machine. Returns (and writes to out_path) the distribution in us and
/// the counts above 100, 250, 500 and 1000 us.
nlohmann::json runTimerProbe(const ProbeOptions& options);

/// CLOCK_REALTIME, us (the clock LCM stamps received datagrams with).
int64_t realtimeUs();

/// Median, p99, p99.9, max and count of a sample (sorted in place). Empty input: count 0 only.
nlohmann::json distribution(std::vector<double>& values);

}  // namespace kitt::soak
