#pragma once
/// @file
/// Starts, watches and stops the processes of a teaching session (not real-time).

#include <sys/types.h>

#include <string>
#include <vector>

namespace kitt::tools {

/// One child process: its name, its command line, the file its output goes to.
struct ChildSpec {
  std::string name;
  std::vector<std::string> argv;  ///< argv[0] is the executable path
  std::string log_path;           ///< stdout and stderr of the child
};

/// How a child ended (or that it still runs).
struct ChildExit {
  std::string name;
  bool running = true;
  int exit_code = 0;  ///< when it exited normally
  int signal = 0;     ///< when a signal ended it
  std::string describe() const;
};

/// A group of children started together and stopped together. Every child gets its own process
/// group so that a signal to the session does not reach it twice.
class ProcessGroup {
 public:
  ProcessGroup() = default;
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;
  /// Stops whatever still runs.
  ~ProcessGroup();

  /// Start @p spec. @throws std::runtime_error when the executable cannot be started.
  void start(const ChildSpec& spec);

  /// The first child that has ended since the last call, if any (non-blocking).
  bool pollExited(ChildExit& exited);

  /// SIGTERM to every running child (in reverse start order, except those named in
  /// @p last, which are stopped after the others), then SIGKILL after @p grace_s seconds.
  /// Returns how each child ended.
  std::vector<ChildExit> stopAll(double grace_s, const std::vector<std::string>& last = {});

  /// The last @p lines lines of a child's log (for error messages).
  static std::string tail(const std::string& path, int lines);

 private:
  struct Child {
    ChildSpec spec;
    pid_t pid = -1;
    ChildExit exit;
  };
  void stopOne(Child& child, double grace_s);
  std::vector<Child> children_;
};

}  // namespace kitt::tools
