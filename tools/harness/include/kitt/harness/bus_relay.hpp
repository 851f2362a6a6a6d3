#pragma once
/// @file
/// A lossless LCM bus for tests: a relay of LCM's tcpq provider (`tcpq://127.0.0.1:PORT`, the
/// protocol of lcm_tcpq.c and lcm-java's TCPService) on a thread of the calling process.
///
/// Over udpm every receiver may drop a datagram (its socket buffer overflows while it is busy,
/// e.g. in an fsync), and each receiver drops on its own, so no monitor on the bus can say what
/// another process received. Over this relay every client connection is a TCP stream and the
/// relay queues what a client has not read yet without a bound: every message published reaches
/// every subscriber of its channel, in the order of each publisher. A test that counts what a
/// process saw can then compare with exactly what was sent.
///
/// The relay can also record what it carries (startRecording): it sees every message once, in
/// the order every client receives them, so a recording needs no logger process and no second
/// copy of each message on the loopback (a logger subscribes to every channel: a third of a
/// lockstep session's bus traffic).
///
/// Not real-time (a thread, std::regex, allocation per message); test and tool code only.

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace lcm {
class LogFile;
}

namespace kitt::harness {

/// What a recording wrote (BusRelay::stopRecording).
struct RecordingCounters {
  int64_t events = 0;        ///< events written
  int64_t bytes = 0;         ///< payload bytes written
  int64_t write_errors = 0;  ///< events the file did not take
};

class BusRelay {
 public:
  /// Listens on 127.0.0.1 (an ephemeral port) and starts the relay thread.
  /// @throws std::runtime_error naming the call that failed.
  BusRelay();
  BusRelay(const BusRelay&) = delete;
  BusRelay& operator=(const BusRelay&) = delete;
  /// Stops the thread and closes every connection.
  ~BusRelay();

  /// The LCM URL of this bus ("tcpq://127.0.0.1:PORT").
  const std::string& url() const { return url_; }
  uint16_t port() const { return port_; }
  /// Messages published on @p channel so far (each counted once, however many subscribers).
  int64_t published(const std::string& channel) const;
  /// Bytes accepted but not yet written to some client (0 once every client has read all).
  int64_t backlog() const { return backlog_.load(); }
  /// Connected clients (a process that ended is gone once the relay has read all it sent).
  int clients() const { return clients_.load(); }
  /// True when @p clients are connected and everything they sent has been written to every
  /// reader: after a process ended, what it published is with its readers' LCM.
  bool settled(int clients) const { return clients_.load() == clients && backlog_.load() == 0; }

  /// Records every message relayed from now on into the LCM event log @p path (overwritten),
  /// as kitt-logger does: event timestamps on the robot's clock, the utime of the last
  /// LWR_STATUS relayed (0 before the first), so a lockstep session's log is the same in every
  /// run. A recording already running is stopped first.
  /// @throws std::runtime_error naming the path when it cannot be written.
  void startRecording(const std::string& path);
  /// Ends the recording (flushes and closes the file). Messages of processes that have ended
  /// are in it once clients() no longer counts them. @return what was written.
  RecordingCounters stopRecording();

 private:
  void run();

  int listen_fd_ = -1;
  int wake_[2] = {-1, -1};
  uint16_t port_ = 0;
  std::string url_;
  std::atomic<bool> stop_{false};
  std::atomic<int64_t> backlog_{0};
  std::atomic<int> clients_{0};
  mutable std::mutex mutex_;
  std::map<std::string, int64_t> published_;
  std::unique_ptr<lcm::LogFile> log_;  // guarded by mutex_
  RecordingCounters recorded_;         // guarded by mutex_
  int64_t robot_utime_ = 0;            // guarded by mutex_: last LWR_STATUS utime, µs
  std::thread thread_;
};

}  // namespace kitt::harness
