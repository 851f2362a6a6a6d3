// The kitt-sim executable with a separate commander process, in a private network namespace
// (loopback only) on a lossless bus (kitt::harness::BusRelay: a lockstep miss is then the sim's
// or the commander's, never a dropped datagram): lockstep trajectory following from a foreign
// working directory (default files found through the source tree), holding after the commander
// dies, identical status streams for identical inputs, SIGTERM shutdown, bad options.

#include <gtest/gtest.h>

#include <map>
#include <memory>
#include <sstream>
#include <string>

#include "kitt/harness/bus_relay.hpp"
#include "kitt/harness/child.hpp"
#include "kitt/harness/netns.hpp"
#include "kitt/test/paths.hpp"

namespace {

struct ProcessRun {
  int exit_code = -1;
  std::map<std::string, std::string> values;  // key=value lines of the commander
  std::string output;
  double number(const std::string& k) const {
    auto it = values.find(k);
    return it == values.end() ? -1e300 : std::stod(it->second);
  }
};

// The bus of this test process's private namespace (entered on first use).
const std::string& busUrl() {
  static const std::string url = [] {
    std::string why;
    if (!kitt::harness::enterPrivateNetwork(&why)) return std::string("no-private-namespace: ") + why;
    static const auto relay = std::make_unique<kitt::harness::BusRelay>();
    return relay->url();
  }();
  return url;
}

// Runs @p script with sh from /tmp inside this process's private namespace.
ProcessRun inNetns(const std::string& script) {
  busUrl();
  const kitt::harness::CommandResult c = kitt::harness::runCommand("cd /tmp && " + script);
  ProcessRun r;
  r.exit_code = c.exit_code;
  r.output = c.output;
  std::istringstream lines(r.output);
  std::string line;
  while (std::getline(lines, line)) {
    const auto eq = line.find('=');
    if (eq != std::string::npos && line.find(' ') == std::string::npos) {
      r.values[line.substr(0, eq)] = line.substr(eq + 1);
    }
  }
  return r;
}

std::string sim() { return kitt::test::binDir() + "/kitt-sim --lcm-url \"" + busUrl() + "\""; }
std::string commander() {
  return kitt::test::binaryDir() + "/tests/sim_commander --url \"" + busUrl() + "\"";
}

// The simulator in lockstep for @p duration s and the commander; the shell's exit code is the
// simulator's.
ProcessRun lockstepRun(double duration, const std::string& sim_args, const std::string& cmd_args) {
  std::ostringstream s;
  s << sim() << " --lockstep --duration " << duration << " " << sim_args << " & pid=$!; "
    << commander() << " --until " << duration << " " << cmd_args << "; wait $pid; code=$?; "
    << "echo sim_exit=$code; exit $code";
  return inNetns(s.str());
}

TEST(SimExecutable, LockstepFollowsTheTrajectory) {
  // A lockstep timeout far above any scheduling stall: a miss is an unanswered status.
  const ProcessRun r = lockstepRun(1.0, "--lockstep-timeout 10", "");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.number("last_utime"), 1000000) << r.output;
  EXPECT_LE(r.number("max_error"), 1e-4) << r.output;
  EXPECT_GE(r.number("statuses"), 1001) << r.output;
  EXPECT_EQ(r.number("misses"), 0) << r.output;
  EXPECT_EQ(r.number("rejected"), 0) << r.output;
}

TEST(SimExecutable, HoldsAfterTheCommanderDies) {
  // Answers until 0.6 s; then every step waits out the 5 ms lockstep timeout.
  const ProcessRun r = lockstepRun(0.75, "--lockstep-timeout 0.005", "--kill-at 0.6 --late 0.65");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.number("last_utime"), 750000) << r.output;
  EXPECT_LE(r.number("max_speed_late"), 1e-3) << r.output;
  EXPECT_EQ(r.number("holding"), 1) << r.output;
  EXPECT_EQ(r.number("hold_events"), 1) << r.output;
  EXPECT_GE(r.number("misses"), 140) << r.output;
}

TEST(SimExecutable, TwoLockstepRunsGiveIdenticalStatusStreams) {
  const ProcessRun a = lockstepRun(0.6, "", "");
  const ProcessRun b = lockstepRun(0.6, "", "");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  ASSERT_EQ(b.exit_code, 0) << b.output;
  ASSERT_NE(a.values.count("hash"), 0U);
  EXPECT_EQ(a.values.at("hash"), b.values.at("hash"));
}

TEST(SimExecutable, StopsCleanlyOnSigterm) {
  // Free running at wall-clock rate with no commander; a listener waits for 0.2 s of statuses.
  const ProcessRun r = inNetns(sim() + " & pid=$!; " + commander() +
                        " --answer 0 --until 0.2; kill -TERM $pid; wait $pid; echo sim_exit=$?");
  EXPECT_EQ(r.values.count("sim_exit") ? r.values.at("sim_exit") : "", "0") << r.output;
  EXPECT_GE(r.number("last_utime"), 200000) << r.output;
  EXPECT_NE(r.output.find("simulated in"), std::string::npos) << r.output;
}

TEST(SimExecutable, BadOptionsAndFilesFailWithAMessage) {
  ProcessRun r = inNetns(sim() + " --urdf /nonexistent.urdf --duration 0.01");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("nonexistent.urdf"), std::string::npos) << r.output;
  r = inNetns(sim() + " --mode velocity");
  EXPECT_NE(r.exit_code, 0) << r.output;
  r = inNetns(sim() + " --rate -1 --duration 0.01");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("rate"), std::string::npos) << r.output;
  r = inNetns(sim() + " --config robots/test_arm7.yaml --rate 0 --duration 0.05");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("test_arm7.urdf (7 joints, base to tool)"), std::string::npos) << r.output;
  r = inNetns(sim() + " --urdf robots/test_arm7.urdf --rate 0 --duration 0.05");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("link_0"), std::string::npos) << r.output;
  // The arm's channels from options (kitt/core/channels.hpp): names checked before the run.
  r = inNetns(sim() + " --config robots/test_arm7.yaml --rate 0 --duration 0.05 "
                      "--status-channel IIWA_STATUS --command-channel IIWA_COMMAND");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  r = inNetns(sim() + " --rate 0 --duration 0.05 --status-channel 'IIWA.*'");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("--status-channel = 'IIWA.*' is invalid"), std::string::npos) << r.output;
}

}  // namespace
