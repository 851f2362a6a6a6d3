#include "multicast.hpp"

#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace kitt::tools {

namespace {
constexpr const char* kNetnsEnv = "KITT_SESSION_NETNS";

struct Echo {
  bool received = false;
  void onMessage(const lcm::ReceiveBuffer* /*rbuf*/, const std::string& /*channel*/) {
    received = true;
  }
};
}  // namespace

bool multicastWorks(const std::string& url, int timeout_ms) {
  lcm::LCM lcm(url);
  if (!lcm.good()) return false;
  Echo echo;
  const std::string channel = "KITT_SESSION_SELFTEST_" + std::to_string(::getpid());
  lcm.subscribe(channel, &Echo::onMessage, &echo);
  const char byte = 1;
  if (lcm.publish(channel, &byte, 1) != 0) return false;
  for (int waited = 0; waited < timeout_ms && !echo.received; waited += 50) {
    if (lcm.handleTimeout(50) < 0) return false;
  }
  return echo.received;
}

std::string multicastHelp() {
  return "UDP multicast does not work on this machine (LCM needs it for udpm://). As root, either\n"
         "  enable it on loopback:  ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo\n"
         "  or let kitt-session run in a private network namespace: run it as root (it does so\n"
         "  by itself) or pass --netns.";
}

bool inPrivateNetns() { return std::getenv(kNetnsEnv) != nullptr; }

std::string reexecInPrivateNetns(const std::vector<std::string>& argv) {
  if (::geteuid() != 0) return "a private network namespace needs root";
  ::setenv(kNetnsEnv, "1", 1);
  std::vector<std::string> full = {
      "unshare", "-n", "sh", "-c",
      "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && "
      "exec \"$@\"",
      "sh"};
  full.insert(full.end(), argv.begin(), argv.end());
  std::vector<char*> c_argv;
  for (std::string& a : full) c_argv.push_back(a.data());
  c_argv.push_back(nullptr);
  ::execvp("unshare", c_argv.data());
  return std::string("cannot run unshare: ") + std::strerror(errno);
}

}  // namespace kitt::tools
