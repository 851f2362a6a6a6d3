#include "kitt/harness/netns.hpp"

#include <fcntl.h>
#include <lcm/lcm-cpp.hpp>
#include <sched.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace kitt::harness {

namespace {

// Set in the environment of a program that runs in the namespace made for it.
constexpr const char* kNetnsEnv = "KITT_PRIVATE_NETNS";

struct Echo {
  bool received = false;
  void onMessage(const lcm::ReceiveBuffer* /*rbuf*/, const std::string& /*channel*/) {
    received = true;
  }
};

}  // namespace

int shell(const std::string& command) {
  const int st = std::system(command.c_str());
  return (st != -1 && WIFEXITED(st)) ? WEXITSTATUS(st) : -1;
}

bool setUpLoopbackMulticast(std::string* error) {
  const char* steps[] = {"ip link set lo up", "ip link set lo multicast on",
                         "ip route add 224.0.0.0/4 dev lo"};
  for (const char* step : steps) {
    if (shell(std::string(step) + " 2>&1") != 0) {
      if (error != nullptr) *error = std::string("'") + step + "' failed";
      return false;
    }
  }
  return true;
}

bool enterPrivateNetwork(std::string* error) {
  static std::string why;
  static const bool ok = [] {
    if (::unshare(CLONE_NEWNET) != 0) {
      why = std::string("unshare(CLONE_NEWNET): ") + std::strerror(errno) + " (needs root)";
      return false;
    }
    return setUpLoopbackMulticast(&why);
  }();
  if (!ok && error != nullptr) *error = why;
  return ok;
}

bool enterPrivateMounts(std::string* error) {
  static std::string why;
  static const bool ok = [] {
    if (::unshare(CLONE_NEWNS) != 0) {
      why = std::string("unshare(CLONE_NEWNS): ") + std::strerror(errno) + " (needs root)";
      return false;
    }
    if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
      why = std::string("mount --make-rprivate /: ") + std::strerror(errno);
      return false;
    }
    return true;
  }();
  if (!ok && error != nullptr) *error = why;
  return ok;
}

bool inPrivateNetns() { return std::getenv(kNetnsEnv) != nullptr; }

std::string execInPrivateNetns(const std::string& program, const std::vector<std::string>& argv) {
  if (::geteuid() != 0) return "a private network namespace needs root";
  if (argv.empty()) return "no command line to execute";
  std::string why;
  if (!enterPrivateNetwork(&why)) return why;
  ::setenv(kNetnsEnv, "1", 1);
  std::vector<std::string> copy = argv;
  std::vector<char*> c_argv;
  for (std::string& a : copy) c_argv.push_back(a.data());
  c_argv.push_back(nullptr);
  ::execvp(program.c_str(), c_argv.data());
  return "cannot run " + program + ": " + std::strerror(errno);
}

std::string reexecInPrivateNetns(const std::vector<std::string>& argv) {
  return execInPrivateNetns("/proc/self/exe", argv);
}

bool multicastWorks(const std::string& url, int timeout_ms) {
  lcm::LCM lcm(url);
  if (!lcm.good()) return false;
  Echo echo;
  const std::string channel = "KITT_SELFTEST_" + std::to_string(::getpid());
  lcm.subscribe(channel, &Echo::onMessage, &echo);
  const char byte = 1;
  if (lcm.publish(channel, &byte, 1) != 0) return false;
  for (int waited = 0; waited < timeout_ms && !echo.received; waited += 50) {
    if (lcm.handleTimeout(50) < 0) return false;
  }
  return echo.received;
}

std::string multicastHelp(const std::string& program) {
  return "UDP multicast does not work on this machine (LCM needs it for udpm://). As root, either\n"
         "  enable it on loopback:  ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo\n"
         "  or let " + program + " run in a private network namespace: run it as root (it does\n"
         "  so by itself).";
}

NetnsHolder::~NetnsHolder() {
  if (fd_ >= 0) ::close(fd_);
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
}

bool NetnsHolder::start(std::string* error) {
  int ready[2];
  if (::pipe(ready) != 0) return false;
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) return false;
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    ::close(ready[0]);
    char ok = (::getppid() == parent && ::unshare(CLONE_NEWNET) == 0) ? 1 : 0;
    [[maybe_unused]] const ssize_t n = ::write(ready[1], &ok, 1);
    ::close(ready[1]);
    if (ok == 0) ::_exit(1);
    while (true) ::pause();  // holds the namespace until killed
  }
  pid_ = pid;
  ::close(ready[1]);
  char ok = 0;
  const ssize_t n = ::read(ready[0], &ok, 1);
  ::close(ready[0]);
  if (n != 1 || ok != 1) {
    if (error != nullptr) *error = "the namespace holder could not unshare(CLONE_NEWNET)";
    return false;
  }
  fd_ = ::open(("/proc/" + std::to_string(pid_) + "/ns/net").c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0 && error != nullptr) *error = std::string("open ns/net: ") + std::strerror(errno);
  return fd_ >= 0;
}

int NetnsHolder::shell(const std::string& command) const {
  return harness::shell("nsenter --net=/proc/" + std::to_string(pid_) + "/ns/net sh -c '" +
                        command + "'");
}

}  // namespace kitt::harness
