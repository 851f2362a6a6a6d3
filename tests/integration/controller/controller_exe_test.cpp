// The kitt-controller and kitt-sim executables as two processes over udpm inside a private
// network namespace (loopback only), the sim in lockstep: every status is answered (no lockstep
// miss, no rejected command), and the controller exits cleanly on SIGTERM with its summary.
// Also the command line: --help, and a bad config file is reported with the key named.

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <regex>
#include <string>

#include "kitt/test/paths.hpp"

namespace {

constexpr const char* kUrl = "udpm://239.255.76.67:7667?ttl=0";

struct ProcessResult {
  int exit_code = -1;
  std::string output;
};

ProcessResult shell(const std::string& cmd) {
  ProcessResult r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 512> buf{};
  while (fgets(buf.data(), static_cast<int>(buf.size()), p) != nullptr) r.output += buf.data();
  const int st = pclose(p);
  r.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

long long field(const std::string& text, const std::string& pattern) {
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(pattern))) return -1;
  return std::stoll(m[1].str());
}

TEST(ControllerExecutable, AnswersEveryStatusOfTheSimOverUdpInLockstep) {
  const std::string bin = kitt::test::binDir();
  const std::string url = std::string("\"") + kUrl + "\"";
  const std::string script =
      "ip link set lo up || exit 90; ip link set lo multicast on || exit 91; "
      "ip route add 224.0.0.0/4 dev lo || exit 92; cd /tmp || exit 93; " +
      bin + "/kitt-controller --lcm-url " + url + " & cpid=$!; " + bin +
      "/kitt-sim --lcm-url " + url + " --lockstep --duration 2 ; code=$?; kill -TERM $cpid; "
      "wait $cpid; echo controller_exit=$?; exit $code";
  const ProcessResult r = shell("unshare -n sh -c '" + script + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(field(r.output, "controller_exit=(\\d+)"), 0) << r.output;
  EXPECT_EQ(field(r.output, "lockstep misses (\\d+)"), 0) << r.output;
  EXPECT_EQ(field(r.output, "rejected (\\d+), stale"), 0) << r.output;
  // 2000 steps, the first 250 ms inside the sim's start-up guard.
  EXPECT_GE(field(r.output, "commands accepted (\\d+)"), 1700) << r.output;
  EXPECT_GE(field(r.output, "kitt-controller: (\\d+) statuses"), 2000) << r.output;
  EXPECT_EQ(field(r.output, "(\\d+) rejected inputs"), 0) << r.output;
}

TEST(ControllerExecutable, HelpAndConfigErrors) {
  const std::string exe = kitt::test::binDir() + "/kitt-controller";
  const ProcessResult help = shell(exe + " --help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* option : {"--lcm-url", "--urdf", "--base", "--tip", "--config", "--robot"}) {
    EXPECT_NE(help.output.find(option), std::string::npos) << option;
  }
  const std::string bad = std::string(::testing::TempDir()) + "/bad_controller_exe.yaml";
  FILE* f = std::fopen(bad.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs("fs: -3\n", f);
  std::fclose(f);
  const ProcessResult r = shell(exe + " --lcm-url memq:// --config " + bad);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("'fs' = -3"), std::string::npos) << r.output;
  const ProcessResult tip = shell(exe + " --lcm-url memq:// --tip no_such_link");
  EXPECT_EQ(tip.exit_code, 1);
  EXPECT_NE(tip.output.find("no_such_link"), std::string::npos) << tip.output;
}

}  // namespace
