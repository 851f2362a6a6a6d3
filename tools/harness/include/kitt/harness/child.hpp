#pragma once
/// @file
/// Child processes of kitt's runs (kitt-session, kitt-soak, the integration tests): started with
/// their output in a log file, each in a process group of its own (a signal to the parent's group
/// does not reach it twice; stopping it stops its helpers), killed when the parent dies
/// (PR_SET_PDEATHSIG), stopped with SIGTERM and SIGKILL after a grace period. Not real-time.

#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

namespace kitt::harness {

/// How a child ended (or that it still runs).
struct ChildExit {
  std::string name;
  bool running = true;
  int exit_code = 0;  ///< when it exited normally
  int signal = 0;     ///< when a signal ended it
  /// "NAME exited with status N", "NAME was killed by signal N (Name)", "NAME is running".
  std::string describe() const;
};

struct ChildOptions {
  std::string lcm_url;      ///< non-empty: LCM_DEFAULT_URL in the child's environment
  int netns_fd = -1;        ///< >= 0: the child joins this network namespace first
  bool append_log = false;  ///< append to the log instead of truncating it
};

class Child {
 public:
  Child() = default;
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  /// Stops the child (stop(2.0)) if it still runs.
  ~Child();

  /// Starts @p argv (argv[0] a path, or a name looked up in PATH) with stdout and stderr to
  /// @p log_path and stdin from /dev/null. @throws std::runtime_error "cannot start NAME
  /// (ARGV0): reason" when the log cannot be written or the program cannot be executed.
  void start(const std::string& name, const std::vector<std::string>& argv,
             const std::string& log_path, const ChildOptions& options = {});

  const std::string& name() const { return exit_.name; }
  /// The process id (also after it ended; -1 before start()).
  pid_t pid() const { return pid_; }
  const std::string& logPath() const { return log_path_; }

  /// True while the process runs (reaps it when it has ended).
  bool running();
  /// Sends @p sig to the child's process group.
  void signal(int sig);
  /// SIGKILL to its process group, and reap.
  void kill9();
  /// Waits up to @p timeout_s for the child to end by itself; true if it did.
  bool waitExit(double timeout_s);
  /// SIGTERM, then SIGKILL after @p grace_s; true when it ended within the grace period.
  bool stop(double grace_s = 5.0);

  const ChildExit& exit() const { return exit_; }
  /// "exit 0", "signal 15 (Terminated)", "running".
  std::string describeExit() const;
  /// Ended with exit code 0 or by the SIGTERM of stop().
  bool endedCleanly() const;
  bool exitedWith(int code) const;
  bool killedBy(int sig) const;
  /// The log so far.
  std::string output() const;
  /// Resident set size, kB (VmRSS of /proc/<pid>/status); -1 when it does not run.
  long rssKb() const;

 private:
  void reap(int status);
  pid_t pid_ = -1;
  int pidfd_ = -1;
  std::string log_path_;
  ChildExit exit_;
  bool terminated_by_us_ = false;
};

/// Exit code (-1 when it did not exit normally) and output (stdout and stderr) of a command.
struct CommandResult {
  int exit_code = -1;
  std::string output;
};

/// Runs @p command with /bin/sh and waits for it, capturing its stdout and stderr.
CommandResult runCommand(const std::string& command);

/// One child of a group: its name, its command line, the file its output goes to.
struct ChildSpec {
  std::string name;
  std::vector<std::string> argv;  ///< argv[0] is the executable
  std::string log_path;           ///< stdout and stderr of the child
};

/// Children started together and stopped together.
class ProcessGroup {
 public:
  ProcessGroup() = default;
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;
  /// Stops whatever still runs.
  ~ProcessGroup();

  /// Starts @p spec. @throws std::runtime_error when it cannot be started (Child::start).
  void start(const ChildSpec& spec, const ChildOptions& options = {});

  /// The first child that has ended since the last call, if any (non-blocking).
  bool pollExited(ChildExit& exited);

  /// Stops every running child (in reverse start order, those named in @p last after the
  /// others), each with SIGTERM and SIGKILL after @p grace_s. Returns how each child ended.
  std::vector<ChildExit> stopAll(double grace_s, const std::vector<std::string>& last = {});

  /// The last @p lines lines of a log (for error messages), each prefixed with "    | ".
  static std::string tail(const std::string& path, int lines);

 private:
  struct Member {
    std::unique_ptr<Child> child;
    bool reported = false;
  };
  std::vector<Member> children_;
};

}  // namespace kitt::harness
