// The kitt-controller and kitt-sim executables as two processes in a private network namespace
// (loopback only) on a lossless bus (kitt::harness::BusRelay), the sim in lockstep: every status
// is answered (no lockstep miss, no rejected command), and the controller exits cleanly on
// SIGTERM with its summary. Also the command line: --help, and a bad config file is reported
// with the key named.

#include <gtest/gtest.h>

#include <regex>
#include <string>

#include "kitt/harness/bus_relay.hpp"
#include "kitt/harness/child.hpp"
#include "kitt/harness/netns.hpp"
#include "kitt/test/paths.hpp"

namespace {

using ProcessResult = kitt::harness::CommandResult;

ProcessResult shell(const std::string& cmd) { return kitt::harness::runCommand(cmd); }

long long field(const std::string& text, const std::string& pattern) {
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(pattern))) return -1;
  return std::stoll(m[1].str());
}

TEST(ControllerExecutable, AnswersEveryStatusOfTheSimInLockstep) {
  std::string why;
  ASSERT_TRUE(kitt::harness::enterPrivateNetwork(&why)) << why;
  // Lossless, and a lockstep timeout far above any scheduling stall (0.5 s, the default, was
  // reached once at a load average of 19): a miss is then an unanswered status.
  const kitt::harness::BusRelay relay;
  const std::string bin = kitt::test::binDir();
  const std::string url = "\"" + relay.url() + "\"";
  const std::string script = "cd /tmp || exit 93; " + bin + "/kitt-controller --lcm-url " + url +
                             " & cpid=$!; " + bin + "/kitt-sim --lcm-url " + url +
                             " --lockstep --lockstep-timeout 10 --duration 2 ; code=$?; "
                             "kill -TERM $cpid; "
                             "wait $cpid; echo controller_exit=$?; exit $code";
  const ProcessResult r = shell(script);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(field(r.output, "controller_exit=(\\d+)"), 0) << r.output;
  EXPECT_EQ(field(r.output, "lockstep misses (\\d+)"), 0) << r.output;
  EXPECT_EQ(field(r.output, "rejected (\\d+), stale"), 0) << r.output;
  // 2000 steps and the status at 0, every one answered; the first 250 ms inside the sim's
  // start-up guard (exact: the bus is lossless).
  EXPECT_EQ(field(r.output, "commands accepted (\\d+)"), 1750) << r.output;
  EXPECT_EQ(field(r.output, "guarded (\\d+)"), 250) << r.output;
  // Every status it received answered (the sim repeats its first status until it is answered;
  // the last one may come after the controller was stopped).
  const long long statuses = field(r.output, "kitt-controller: (\\d+) statuses");
  EXPECT_GE(statuses, 2000) << r.output;
  const long long commands = field(r.output, "statuses, (\\d+) commands");
  EXPECT_LE(commands, statuses) << r.output;
  EXPECT_GE(commands, statuses - 1) << r.output;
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
  // The robot configuration's cell limit caps the controller's velocity_scale (0.5 in
  // robots/controller.yaml), and a bad channel name is refused before anything starts.
  const std::string robot = std::string(::testing::TempDir()) + "/cell_controller_exe.yaml";
  f = std::fopen(robot.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs(("urdf: " + kitt::test::lwrUrdfPath() +
              "\nbase_link: link_0\ntip_link: link_7\nhome: [0, 0.85, 0, -1.6, 0, 0.7, 0]\n"
              "limits: {velocity_scale: 0.2}\n").c_str(), f);
  std::fclose(f);
  const ProcessResult cell = shell(exe + " --lcm-url memq:// --robot " + robot);
  EXPECT_EQ(cell.exit_code, 1);
  EXPECT_NE(cell.output.find("'velocity_scale' = 0.5: expected at most 0.2"), std::string::npos)
      << cell.output;
  const ProcessResult channel = shell(exe + " --lcm-url memq:// --command-channel 'A B'");
  EXPECT_EQ(channel.exit_code, 1);
  EXPECT_NE(channel.output.find("--command-channel = 'A B' is invalid"), std::string::npos)
      << channel.output;
}

}  // namespace
