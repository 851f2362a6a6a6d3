#pragma once
/// @file
/// Helpers of the fault-injection and multi-host tests: private network (and mount) namespaces,
/// child processes of the kitt executables with their output in a log file, an LCM bus monitor
/// that records what the processes publish, and polling with a deadline (never sleeps as
/// synchronisation). Not real-time; test code only.

#include <lcm/lcm-cpp.hpp>
#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "kitt/demonstration_t.hpp"
#include "kitt/learner_status_t.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt::faults {

/// The bus every test process uses inside its private namespace (ttl 0: loopback only).
inline constexpr const char* kLoopbackUrl = "udpm://239.255.76.67:7667?ttl=0";

/// Moves the calling process (once) into a new network namespace with lo up and a multicast
/// route on lo, so that udpm traffic stays private to the test. Needs root. Returns false (with
/// the reason in @p error) on failure.
bool enterPrivateNetwork(std::string* error = nullptr);

/// Moves the calling process (once) into a new mount namespace whose mounts do not propagate
/// back to the host. Needs root.
bool enterPrivateMounts(std::string* error = nullptr);

/// Runs @p command with /bin/sh; returns its exit code (-1 when it did not exit normally).
int shell(const std::string& command);

/// A child process; stdout and stderr go to a log file. It is killed (SIGKILL) when this
/// object goes away and when the test process dies (PR_SET_PDEATHSIG).
class Child {
 public:
  Child() = default;
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child();

  /// Starts @p argv (argv[0] an absolute path) with LCM_DEFAULT_URL = @p lcm_url in its
  /// environment; when @p netns_fd >= 0 the child joins that network namespace first.
  /// Returns false if it could not be started (reason in the log).
  bool start(const std::vector<std::string>& argv, const std::string& log_path,
             const std::string& lcm_url, int netns_fd = -1);

  pid_t pid() const { return pid_; }
  /// True while the process has not been reaped.
  bool running();
  void signal(int sig);
  /// SIGKILL and reap.
  void kill9();
  /// Waits up to @p timeout_s for the exit; true if it exited (status()).
  bool waitExit(double timeout_s);
  /// SIGTERM, then SIGKILL after @p grace_s; true if it ended on the SIGTERM by itself.
  bool stop(double grace_s = 5.0);
  int status() const { return status_; }
  bool exitedWith(int code) const;
  bool killedBy(int sig) const;
  /// The log so far.
  std::string output() const;
  const std::string& logPath() const { return log_; }

 private:
  pid_t pid_ = -1;
  int status_ = 0;
  std::string log_;
};

/// A holder process in a new network namespace of its own (a second "machine"); its
/// namespace lives as long as the holder. netnsFd() is for Child::start.
class NetnsHolder {
 public:
  NetnsHolder() = default;
  NetnsHolder(const NetnsHolder&) = delete;
  NetnsHolder& operator=(const NetnsHolder&) = delete;
  ~NetnsHolder();
  bool start(std::string* error = nullptr);
  pid_t pid() const { return pid_; }
  int netnsFd() const { return fd_; }
  /// Runs @p command with /bin/sh inside the namespace (nsenter); returns its exit code.
  int shell(const std::string& command) const;

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
};

/// What a test sees on the bus: the last message of each kind and a few derived facts.
/// Subscribes on construction; handle it with waitFor().
class BusMonitor {
 public:
  explicit BusMonitor(lcm::LCM& lcm);

  kitt::lwr_status_t status;  ///< last LWR_STATUS
  int64_t statuses = 0;
  kitt::lwr_command_t command;  ///< last LWR_COMMAND
  int64_t commands = 0;
  kitt::ttc_status_t ttc;  ///< last TTC_STATUS
  int64_t ttcs = 0;
  kitt::lwr_fri_state_t fri_state;  ///< last LWR_FRI_STATE
  int64_t fri_states = 0;
  kitt::learner_status_t learner;  ///< last LEARNER_STATUS
  int64_t learner_statuses = 0;
  std::vector<kitt::primitive_t> primitives;  ///< every PRIMITIVE, in order
  std::vector<std::string> learner_events;    ///< every non-empty LEARNER_STATUS event
  std::vector<kitt::demonstration_t> demonstrations;  ///< every DEMONSTRATION, in order
  int64_t undecodable = 0;  ///< messages of the watched channels this monitor could not decode

  /// When set, messages for which it returns true are not looked at (e.g. injected garbage).
  std::function<bool(const void* data, size_t size)> ignore;
  /// Called for every decoded LWR_STATUS / LWR_COMMAND (after the fields above are updated).
  std::function<void(const kitt::lwr_status_t&)> on_status;
  std::function<void(const kitt::lwr_command_t&)> on_command;

  /// Highest version of @p name seen on PRIMITIVE (0: none).
  int primitiveVersion(const std::string& name) const;
  /// Version and queue length of @p name in the last LEARNER_STATUS (0 when absent).
  int learnerVersion(const std::string& name) const;
  int learnerQueue(const std::string& name) const;
  /// True when some LEARNER_STATUS event contains @p text.
  bool learnerSaid(const std::string& text) const;
  /// What was seen, in a few lines (for failure messages).
  std::string summary() const;

 private:
  bool ignored(const lcm::ReceiveBuffer* rbuf) const;
  void onStatus(const lcm::ReceiveBuffer* rbuf, const std::string&);
  void onCommand(const lcm::ReceiveBuffer* rbuf, const std::string&);
  void onTtc(const lcm::ReceiveBuffer* rbuf, const std::string&);
  void onFriState(const lcm::ReceiveBuffer* rbuf, const std::string&);
  void onLearner(const lcm::ReceiveBuffer* rbuf, const std::string&);
  void onPrimitive(const lcm::ReceiveBuffer* rbuf, const std::string&);
  void onDemonstration(const lcm::ReceiveBuffer* rbuf, const std::string&);
};

/// Handles @p lcm (5 ms waits) until @p done() holds or @p timeout_s of wall time pass; also
/// stops early when @p abort() holds (e.g. a child died). @p each runs once per iteration
/// (e.g. a traffic injector). Returns done().
bool waitFor(lcm::LCM& lcm, const std::function<bool()>& done, double timeout_s,
             const std::function<bool()>& abort = {}, const std::function<void()>& each = {});

/// The teaching loop on a running kitt-sim (lockstep), kitt-controller and kitt-learner with
/// an empty store, driven from the bus as an operator would: five BATCH demonstrations of "ee"
/// from the flange's position and FIT (v1 comes back on PRIMITIVE); EXECUTE v1 with a 25 N
/// push on the flange (SIM_PUSH, 1 s from 0.8 s of execution), after which the controller
/// publishes a REFINEMENT, the learner refines it (v2); EXECUTE again runs v2 to its end.
struct RoundTrip {
  kitt::primitive_t v1;
  kitt::primitive_t v2;
  kitt::demonstration_t refinement;  ///< the controller's
  int executed_version = 0;          ///< TTC_STATUS primitive_version of the last execution
  double push_displacement = 0.0;    ///< m, largest flange deviation from v1's reference
  double wall_s = 0.0;
  std::string failed;  ///< which step failed (empty: all done)
};
/// @p abort and @p each as in waitFor; @p step_timeout_s bounds every step.
RoundTrip runRoundTrip(lcm::LCM& lcm, BusMonitor& bus, const std::function<bool()>& abort,
                       const std::function<void()>& each = {}, double step_timeout_s = 60.0);

/// Publishes a TEACH_COMMAND.
void sendCommand(lcm::LCM& lcm, int32_t sequence, int8_t command, const std::string& primitive,
                 const std::vector<std::pair<std::string, double>>& params = {});

/// A primitive as kitt-learner would publish it, without HMM parameters: a quintic (rest to
/// rest) straight line from @p from to @p to (m, world) over @p duration s, sampled every
/// @p period s, with its velocities.
kitt::primitive_t linePrimitive(const std::string& name, int version, const double (&from)[3],
                                const double (&to)[3], double duration, double period);

/// A BATCH demonstration of "ee" as the controller records it (10 ms samples): @p samples
/// points of a smooth pick-and-place-like path from @p start (m, world), 0.15 m along y with a
/// 0.08 m lift; variant @p k is shifted by 2 mm per k along x.
kitt::demonstration_t batchDemonstration(const std::string& id, int k, int samples,
                                         const double (&start)[3]);

/// A REFINEMENT of @p p: its reference trajectory with y shifted by @p dy, blended in with a
/// smoothstep over 2 s from @p correction_start (s).
kitt::demonstration_t refinementOf(const kitt::primitive_t& p, const std::string& id, double dy,
                                   double correction_start);

/// Files in @p dir whose name ends with @p suffix (0 when the folder does not exist).
int countFiles(const std::filesystem::path& dir, const std::string& suffix);
/// Temporary files of an atomic write (".tmp-" in the name) anywhere below @p root.
int countTemporaries(const std::filesystem::path& root);

/// Path of a fresh, empty temporary directory for this test (removed first if it exists).
std::string freshTempDir(const std::string& name);

}  // namespace kitt::faults
