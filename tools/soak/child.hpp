#pragma once
/// @file
/// One child process of the soak: started with its output in a log file, its resident memory
/// read from /proc, stopped with SIGTERM (SIGKILL after a grace period). Not real-time.

#include <sys/types.h>

#include <string>
#include <vector>

namespace kitt::soak {

class Child {
 public:
  /// Starts argv[0] (a path, or a name looked up in PATH) with stdout and stderr appended to
  /// @p log_path. @throws std::runtime_error naming the program when it cannot be started.
  Child(std::string name, const std::vector<std::string>& argv, const std::string& log_path);
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  /// Stops the child if it still runs.
  ~Child();

  const std::string& name() const { return name_; }
  pid_t pid() const { return pid_; }
  const std::string& logPath() const { return log_path_; }

  /// True while the process runs (reaps it when it has ended).
  bool running();
  /// Resident set size, kB (VmRSS of /proc/<pid>/status); -1 when it does not run.
  long rssKb() const;
  /// SIGTERM, then SIGKILL after @p grace_s. Returns a description of how it ended
  /// ("exit 0", "signal 15 (Terminated)").
  std::string stop(double grace_s);
  /// Waits up to @p timeout_s for the child to end by itself; true if it did.
  bool waitExit(double timeout_s);
  /// How it ended, once it has (see stop()); "running" before.
  std::string describeExit() const;
  /// True when it ended with exit code 0 or by the SIGTERM of stop().
  bool endedCleanly() const;

 private:
  void reap(int status);
  std::string name_;
  std::string log_path_;
  pid_t pid_ = -1;
  bool ended_ = false;
  bool terminated_by_us_ = false;
  int exit_code_ = 0;
  int signal_ = 0;
};

}  // namespace kitt::soak
