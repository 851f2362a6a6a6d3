#include "child.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace kitt::soak {

Child::Child(std::string name, const std::vector<std::string>& argv, const std::string& log_path)
    : name_(std::move(name)), log_path_(log_path) {
  if (argv.empty()) throw std::runtime_error(name_ + ": empty command line");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log_path.c_str(),
                                   O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  std::vector<char*> c_argv;
  std::vector<std::string> copy = argv;
  for (std::string& a : copy) c_argv.push_back(a.data());
  c_argv.push_back(nullptr);
  const int rc = posix_spawnp(&pid_, c_argv[0], &actions, nullptr, c_argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    pid_ = -1;
    throw std::runtime_error(name_ + ": cannot start " + argv[0] + ": " + std::strerror(rc));
  }
}

Child::~Child() {
  if (pid_ > 0 && !ended_) stop(2.0);
}

void Child::reap(int status) {
  ended_ = true;
  if (WIFEXITED(status)) exit_code_ = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) signal_ = WTERMSIG(status);
}

bool Child::running() {
  if (pid_ <= 0 || ended_) return false;
  int status = 0;
  const pid_t r = ::waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    reap(status);
    return false;
  }
  return true;
}

long Child::rssKb() const {
  if (pid_ <= 0 || ended_) return -1;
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

bool Child::waitExit(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (running()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

std::string Child::stop(double grace_s) {
  if (running()) {
    terminated_by_us_ = true;
    ::kill(pid_, SIGTERM);
    if (!waitExit(grace_s)) {
      ::kill(pid_, SIGKILL);
      int status = 0;
      if (::waitpid(pid_, &status, 0) == pid_) reap(status);
    }
  }
  return describeExit();
}

std::string Child::describeExit() const {
  if (!ended_) return "running";
  if (signal_ != 0) return "signal " + std::to_string(signal_) + " (" + strsignal(signal_) + ")";
  return "exit " + std::to_string(exit_code_);
}

bool Child::endedCleanly() const {
  return ended_ && ((signal_ == 0 && exit_code_ == 0) || (terminated_by_us_ && signal_ == SIGTERM));
}

}  // namespace kitt::soak
