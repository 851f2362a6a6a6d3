#pragma once
/// kitt-logger: records every message of an LCM bus into a standard LCM event log, like
/// lcm-logger, but without losing messages under load. lcm-logger's subscription keeps LCM's
/// default queue of 30 messages (it never calls lcm_subscription_set_queue_capacity: not among
/// the symbols of /usr/bin/lcm-logger; "first one wins": new messages are dropped), so
/// a writer descheduled for 3 ms on a bus of 10,000 messages/s (kitt-sim in lockstep faster than
/// real time) loses them: 5 % of LWR_STATUS and single TEACH_COMMANDs were missing from session
/// logs on a loaded 2-core machine. Here the queue holds `queue_capacity` messages, the socket
/// asks for a 4 MiB receive buffer, and the writer counts what it wrote. Not real-time.
///
/// Event timestamps are the robot's clock by default: the utime of the last LWR_STATUS received
/// (simulated time under kitt-sim; 0 before the first status), so a lockstep session's log plays
/// back (`lcm-logplayer -s 1`) at the robot's pace, and two runs of a session give the same
/// timestamps. `robot_clock = false` writes the receive time instead (µs since the epoch, as
/// lcm-logger), for a bus without a robot.

#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

namespace kitt::tools {

struct LoggerConfig {
  std::string lcm_url;                 ///< bus; udpm URLs get recv_buf_size=4194304 added
  std::string path;                    ///< log file, overwritten
  int queue_capacity = 1'000'000;      ///< messages LCM may hold for the writer (~1 KiB each)
  bool robot_clock = true;             ///< timestamps from LWR_STATUS utime (else receive time)
  std::string status_channel = "LWR_STATUS";  ///< the arm's status channel (--status-channel)
};

struct LoggerCounters {
  int64_t events = 0;  ///< events written
  int64_t bytes = 0;   ///< payload bytes written
  int64_t write_errors = 0;
};

class Logger {
 public:
  /// Opens the bus and the file. @throws kitt::core::ConfigError naming the URL or the path.
  explicit Logger(const LoggerConfig& config);

  /// Records until @p stop becomes true, then writes what is still queued and flushes.
  /// @return the counters.
  LoggerCounters run(const std::atomic<bool>& stop);

  /// udpm URL with the logger's receive buffer option (other URLs unchanged).
  static std::string withReceiveBuffer(const std::string& url);

 private:
  void onMessage(const lcm::ReceiveBuffer* rbuf, const std::string& channel);

  LoggerConfig config_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<lcm::LogFile> log_;
  LoggerCounters counters_;
  int64_t robot_utime_ = 0;  // utime of the last LWR_STATUS received, µs
};

}  // namespace kitt::tools
