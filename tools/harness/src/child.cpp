#include "kitt/harness/child.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <sstream>
#include <stdexcept>

extern char** environ;

namespace kitt::harness {

namespace {

using Clock = std::chrono::steady_clock;

int pidfdOpen(pid_t pid) {
#ifdef SYS_pidfd_open
  return static_cast<int>(::syscall(SYS_pidfd_open, pid, 0));
#else
  (void)pid;
  return -1;
#endif
}

}  // namespace

std::string ChildExit::describe() const {
  if (running) return name + " is running";
  if (signal != 0) {
    return name + " was killed by signal " + std::to_string(signal) + " (" + strsignal(signal) +
           ")";
  }
  return name + " exited with status " + std::to_string(exit_code);
}

Child::~Child() {
  if (pid_ > 0 && exit_.running) stop(2.0);
  if (pidfd_ >= 0) ::close(pidfd_);
}

void Child::start(const std::string& name, const std::vector<std::string>& argv,
                  const std::string& log_path, const ChildOptions& options) {
  const std::string what = "cannot start " + name + " (" + (argv.empty() ? "" : argv[0]) + "): ";
  if (argv.empty()) throw std::runtime_error(what + "empty command line");
  if (pid_ > 0 && exit_.running) throw std::runtime_error(what + "it already runs");
  if (pidfd_ >= 0) ::close(pidfd_);
  pidfd_ = -1;
  exit_ = ChildExit{};
  exit_.name = name;
  log_path_ = log_path;
  terminated_by_us_ = false;
  // Everything the child needs is prepared before fork (only async-signal-safe calls after).
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const std::string url_entry = "LCM_DEFAULT_URL=" + options.lcm_url;
  std::vector<char*> env;
  for (char** e = environ; *e != nullptr; ++e) {
    if (options.lcm_url.empty() || std::strncmp(*e, "LCM_DEFAULT_URL=", 16) != 0) env.push_back(*e);
  }
  if (!options.lcm_url.empty()) env.push_back(const_cast<char*>(url_entry.c_str()));
  env.push_back(nullptr);
  const int out = ::open(log_path.c_str(),
                         O_WRONLY | O_CREAT | O_CLOEXEC | (options.append_log ? O_APPEND : O_TRUNC),
                         0644);
  if (out < 0) throw std::runtime_error(what + "cannot write " + log_path + ": " + std::strerror(errno));
  // Exec failures come back through a close-on-exec pipe: an empty read means exec succeeded.
  int status_pipe[2];
  if (::pipe2(status_pipe, O_CLOEXEC) != 0) {
    ::close(out);
    throw std::runtime_error(what + "pipe: " + std::strerror(errno));
  }
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(out);
    ::close(status_pipe[0]);
    ::close(status_pipe[1]);
    throw std::runtime_error(what + "fork: " + std::strerror(errno));
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    int err = 0;
    if (::getppid() != parent) ::_exit(126);
    ::dup2(out, STDOUT_FILENO);
    ::dup2(out, STDERR_FILENO);
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, STDIN_FILENO);
    if (options.netns_fd >= 0 && ::setns(options.netns_fd, CLONE_NEWNET) != 0) {
      err = errno;
    } else {
      ::execvpe(args[0], args.data(), env.data());
      err = errno;
    }
    [[maybe_unused]] const ssize_t n = ::write(status_pipe[1], &err, sizeof err);
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also in the child: whichever runs first, the group exists
  ::close(out);
  ::close(status_pipe[1]);
  int err = 0;
  const ssize_t n = ::read(status_pipe[0], &err, sizeof err);
  ::close(status_pipe[0]);
  pid_ = pid;
  if (n == static_cast<ssize_t>(sizeof err)) {
    int st = 0;
    ::waitpid(pid, &st, 0);
    reap(st);
    throw std::runtime_error(what + std::strerror(err));
  }
  pidfd_ = pidfdOpen(pid);
}

void Child::reap(int status) {
  exit_.running = false;
  if (WIFEXITED(status)) exit_.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) exit_.signal = WTERMSIG(status);
}

bool Child::running() {
  if (pid_ <= 0 || !exit_.running) return false;
  int status = 0;
  const pid_t r = ::waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    reap(status);
    return false;
  }
  if (r < 0 && errno == ECHILD) {
    exit_.running = false;  // reaped elsewhere
    return false;
  }
  return true;
}

void Child::signal(int sig) {
  if (pid_ <= 0 || !exit_.running) return;
  if (::kill(-pid_, sig) != 0) ::kill(pid_, sig);
}

void Child::kill9() {
  if (!running()) return;
  signal(SIGKILL);
  int status = 0;
  if (::waitpid(pid_, &status, 0) == pid_) reap(status);
  exit_.running = false;
}

bool Child::waitExit(double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (running()) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) return false;
    const int ms = static_cast<int>(std::min<int64_t>(left.count() + 1, 1000));
    if (pidfd_ >= 0) {
      pollfd p{pidfd_, POLLIN, 0};
      ::poll(&p, 1, ms);  // readable once the process has ended
    } else {
      ::usleep(2000);  // no pidfd: polling the exit against the deadline
    }
  }
  return true;
}

bool Child::stop(double grace_s) {
  if (!running()) return true;
  terminated_by_us_ = true;
  signal(SIGTERM);
  if (waitExit(grace_s)) return true;
  kill9();
  return false;
}

std::string Child::describeExit() const {
  if (exit_.running) return "running";
  if (exit_.signal != 0) {
    return "signal " + std::to_string(exit_.signal) + " (" + strsignal(exit_.signal) + ")";
  }
  return "exit " + std::to_string(exit_.exit_code);
}

bool Child::endedCleanly() const {
  return !exit_.running && ((exit_.signal == 0 && exit_.exit_code == 0) ||
                            (terminated_by_us_ && exit_.signal == SIGTERM));
}

bool Child::exitedWith(int code) const {
  return pid_ > 0 && !exit_.running && exit_.signal == 0 && exit_.exit_code == code;
}

bool Child::killedBy(int sig) const {
  return pid_ > 0 && !exit_.running && exit_.signal == sig;
}

std::string Child::output() const {
  std::ifstream in(log_path_);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

long Child::rssKb() const {
  if (pid_ <= 0 || !exit_.running) return -1;
  std::ifstream in("/proc/" + std::to_string(pid_) + "/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      long kb = -1;
      in >> kb;
      return kb;
    }
    std::string rest;
    std::getline(in, rest);
  }
  return -1;
}

CommandResult runCommand(const std::string& command) {
  CommandResult r;
  FILE* p = ::popen(("exec 2>&1; " + command).c_str(), "r");
  if (p == nullptr) return r;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p) != nullptr) r.output += buf;
  const int st = ::pclose(p);
  r.exit_code = (st != -1 && WIFEXITED(st)) ? WEXITSTATUS(st) : -1;
  return r;
}

// --- ProcessGroup ---------------------------------------------------------------------------

ProcessGroup::~ProcessGroup() { stopAll(2.0); }

void ProcessGroup::start(const ChildSpec& spec, const ChildOptions& options) {
  auto child = std::make_unique<Child>();
  child->start(spec.name, spec.argv, spec.log_path, options);
  children_.push_back({std::move(child), false});
}

bool ProcessGroup::pollExited(ChildExit& exited) {
  for (Member& m : children_) {
    if (m.reported || m.child->running()) continue;
    m.reported = true;
    exited = m.child->exit();
    return true;
  }
  return false;
}

std::vector<ChildExit> ProcessGroup::stopAll(double grace_s, const std::vector<std::string>& last) {
  auto isLast = [&](const Member& m) {
    return std::find(last.begin(), last.end(), m.child->name()) != last.end();
  };
  for (auto it = children_.rbegin(); it != children_.rend(); ++it) {
    if (!isLast(*it)) it->child->stop(grace_s);
  }
  for (auto it = children_.rbegin(); it != children_.rend(); ++it) it->child->stop(grace_s);
  std::vector<ChildExit> out;
  for (const Member& m : children_) out.push_back(m.child->exit());
  return out;
}

std::string ProcessGroup::tail(const std::string& path, int lines) {
  std::ifstream in(path);
  std::deque<std::string> kept;
  std::string line;
  while (std::getline(in, line)) {
    kept.push_back(line);
    if (static_cast<int>(kept.size()) > lines) kept.pop_front();
  }
  std::string out;
  for (const std::string& l : kept) out += "    | " + l + "\n";
  return out;
}

}  // namespace kitt::harness
