#include "process_group.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <deque>
#include <fstream>
#include <stdexcept>
#include <thread>

namespace kitt::tools {

std::string ChildExit::describe() const {
  if (running) return name + " is running";
  if (signal != 0) return name + " was killed by signal " + std::to_string(signal) + " (" +
                          strsignal(signal) + ")";
  return name + " exited with status " + std::to_string(exit_code);
}

ProcessGroup::~ProcessGroup() { stopAll(2.0); }

void ProcessGroup::start(const ChildSpec& spec) {
  std::vector<char*> argv;
  for (const std::string& a : spec.argv) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const int out = ::open(spec.log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (out < 0) {
    throw std::runtime_error("cannot write " + spec.log_path + ": " + std::strerror(errno));
  }
  // Report exec failures through a close-on-exec pipe: an empty read means exec succeeded.
  int status_pipe[2];
  if (::pipe2(status_pipe, O_CLOEXEC) != 0) {
    ::close(out);
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(out);
    throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::dup2(out, STDOUT_FILENO);
    ::dup2(out, STDERR_FILENO);
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, STDIN_FILENO);
    ::execv(argv[0], argv.data());
    const int err = errno;
    [[maybe_unused]] const ssize_t n = ::write(status_pipe[1], &err, sizeof err);
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also in the child: whichever runs first, the group exists
  ::close(out);
  ::close(status_pipe[1]);
  int err = 0;
  const ssize_t n = ::read(status_pipe[0], &err, sizeof err);
  ::close(status_pipe[0]);
  if (n == static_cast<ssize_t>(sizeof err)) {
    ::waitpid(pid, nullptr, 0);
    throw std::runtime_error("cannot start " + spec.name + " (" + spec.argv[0] +
                             "): " + std::strerror(err));
  }
  Child child;
  child.spec = spec;
  child.pid = pid;
  child.exit.name = spec.name;
  children_.push_back(std::move(child));
}

bool ProcessGroup::pollExited(ChildExit& exited) {
  for (Child& c : children_) {
    if (!c.exit.running) continue;
    int status = 0;
    const pid_t r = ::waitpid(c.pid, &status, WNOHANG);
    if (r == c.pid) {
      c.exit.running = false;
      if (WIFSIGNALED(status)) c.exit.signal = WTERMSIG(status);
      if (WIFEXITED(status)) c.exit.exit_code = WEXITSTATUS(status);
      exited = c.exit;
      return true;
    }
  }
  return false;
}

void ProcessGroup::stopOne(Child& c, double grace_s) {
  if (!c.exit.running) return;
  // The whole process group: a child's own helpers stop with it.
  auto signalGroup = [&](int sig) {
    if (::kill(-c.pid, sig) != 0) ::kill(c.pid, sig);
  };
  signalGroup(SIGTERM);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(grace_s);
  while (true) {
    int status = 0;
    const pid_t r = ::waitpid(c.pid, &status, WNOHANG);
    if (r == c.pid || r < 0) {
      c.exit.running = false;
      if (r == c.pid && WIFSIGNALED(status)) c.exit.signal = WTERMSIG(status);
      if (r == c.pid && WIFEXITED(status)) c.exit.exit_code = WEXITSTATUS(status);
      return;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      signalGroup(SIGKILL);
      ::waitpid(c.pid, &status, 0);
      c.exit.running = false;
      c.exit.signal = SIGKILL;
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

std::vector<ChildExit> ProcessGroup::stopAll(double grace_s, const std::vector<std::string>& last) {
  auto isLast = [&](const Child& c) {
    for (const std::string& n : last) {
      if (n == c.spec.name) return true;
    }
    return false;
  };
  for (auto it = children_.rbegin(); it != children_.rend(); ++it) {
    if (!isLast(*it)) stopOne(*it, grace_s);
  }
  for (auto it = children_.rbegin(); it != children_.rend(); ++it) stopOne(*it, grace_s);
  std::vector<ChildExit> out;
  for (const Child& c : children_) out.push_back(c.exit);
  return out;
}

std::string ProcessGroup::tail(const std::string& path, int lines) {
  std::ifstream in(path);
  std::deque<std::string> last;
  std::string line;
  while (std::getline(in, line)) {
    last.push_back(line);
    if (static_cast<int>(last.size()) > lines) last.pop_front();
  }
  std::string out;
  for (const std::string& l : last) out += "    | " + l + "\n";
  return out;
}

}  // namespace kitt::tools
