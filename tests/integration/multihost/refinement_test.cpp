// kitt across two "machines": two network namespaces joined by a veth pair, like two PCs on one
// Ethernet segment. The "robot PC" (this test process's namespace) runs kitt-sim (lockstep) and
// kitt-controller; the "learning PC" runs kitt-learner. LCM is udpm with ttl=1 and a multicast
// route over the veth on each side. The refinement round trip crosses the link both ways: the
// batch demonstrations and FIT go to the learner, PRIMITIVE v1 comes back, the controller's
// REFINEMENT after a pushed execution reaches the learner, v2 comes back and the controller
// executes it. A second test shows why ttl=1: with ttl=0 nothing reaches the other namespace.
// The namespaces vanish with their last process (the holder dies with this test, even when it
// is killed), so nothing is left behind on failure.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <sched.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "fault_support.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::faults {
namespace {

namespace fs = std::filesystem;

constexpr const char* kLanUrl = "udpm://239.255.76.67:7667?ttl=1";
constexpr const char* kRobotAddress = "10.76.67.1";
constexpr const char* kLearningAddress = "10.76.67.2";

// The robot PC: this process, in a new network namespace; the learning PC: a holder process.
// veth kitt-robot <-> kitt-learning, a /24, multicast routed over the veth on both sides.
bool setUpTwoHosts(NetnsHolder& learning_pc, std::string& error) {
  // A private namespace (udpm on lo, replaced by the veth's route below).
  if (!enterPrivateNetwork(&error)) return false;
  // A fresh pair per test: a veth goes away with the namespace of either end.
  if (shell("ip link del kitt-robot 2>/dev/null; "
            "ip link add kitt-robot type veth peer name kitt-learning && "
            "ip addr add " + std::string(kRobotAddress) + "/24 dev kitt-robot && "
            "ip link set kitt-robot up && ip route replace 224.0.0.0/4 dev kitt-robot") != 0) {
    error = "cannot set up the robot side (ip link add ... type veth)";
    return false;
  }
  if (!learning_pc.start(&error)) return false;
  if (shell("ip link set kitt-learning netns " + std::to_string(learning_pc.pid())) != 0) {
    error = "cannot move kitt-learning into the learning namespace";
    return false;
  }
  if (learning_pc.shell("ip link set lo up && ip addr add " + std::string(kLearningAddress) +
                        "/24 dev kitt-learning && ip link set kitt-learning up && "
                        "ip route add 224.0.0.0/4 dev kitt-learning") != 0) {
    error = "cannot set up the learning side";
    return false;
  }
  return true;
}

class MultiHost : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    ASSERT_TRUE(setUpTwoHosts(learning_pc_, error)) << error;
    dir_ = freshTempDir("kitt_multihost");
    lcm_ = std::make_unique<lcm::LCM>(kLanUrl);
    ASSERT_TRUE(lcm_->good());
    bus_ = std::make_unique<BusMonitor>(*lcm_);
  }
  void TearDown() override {
    for (Child* c : {&learner_, &controller_, &sim_}) c->kill9();
    if (!HasFailure()) fs::remove_all(dir_);
  }

  std::string logs() {
    return "--- kitt-sim\n" + sim_.output() + "--- kitt-controller\n" + controller_.output() +
           "--- kitt-learner\n" + learner_.output();
  }

  NetnsHolder learning_pc_;
  std::string dir_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<BusMonitor> bus_;
  Child sim_;
  Child controller_;
  Child learner_;
};

TEST_F(MultiHost, RefinementRoundTripAcrossTwoHosts) {
  // Robot PC: the arm and its controller.
  sim_.start("kitt-sim",
             {test::binDir() + "/kitt-sim", "--lcm-url", kLanUrl, "--lockstep", "--config",
              test::sourcePath("scenarios/robot_task.yaml")},
             dir_ + "/sim.log", {.lcm_url = kLanUrl});
  controller_.start("kitt-controller",
                    {test::binDir() + "/kitt-controller", "--lcm-url", kLanUrl, "--config",
                     test::sourcePath("scenarios/controller_task.yaml")},
                    dir_ + "/controller.log", {.lcm_url = kLanUrl});
  // Learning PC: the learner, in the other namespace.
  learner_.start("kitt-learner",
                 {test::binDir() + "/kitt-learner", "--lcm-url", kLanUrl, "--store",
                  dir_ + "/store"},
                 dir_ + "/learner.log",
                 {.lcm_url = kLanUrl, .netns_fd = learning_pc_.netnsFd()});
  const auto abort = [&] {
    return !sim_.running() || !controller_.running() || !learner_.running();
  };
  const RoundTrip r = runRoundTrip(*lcm_, *bus_, abort);
  ASSERT_TRUE(r.failed.empty()) << "failed at: " << r.failed << "\n" << bus_->summary() << logs();
  // Batch demonstrations and FIT crossed to the learner; v1 came back.
  EXPECT_EQ(r.v1.version, 1);
  EXPECT_GT(r.v1.num_samples, 300);
  // The controller's refinement crossed to the learner (it says so on LEARNER_STATUS, which
  // crossed back), v2 came back, and the controller executed v2.
  EXPECT_EQ(r.refinement.primitive, "ee");
  EXPECT_EQ(r.refinement.base_version, 1);
  EXPECT_TRUE(bus_->learnerSaid("stored refinement " + r.refinement.id)) << logs();
  EXPECT_EQ(r.v2.version, 2);
  EXPECT_EQ(r.executed_version, 2);
  EXPECT_GT(r.push_displacement, 0.01) << "the push did not move the flange";
  // The refined reference differs from v1 after the correction, not before it.
  EXPECT_EQ(r.v2.position.front(), r.v1.position.front());
  double moved = 0.0;
  for (size_t k = 0; k < r.v1.position.size() && k < r.v2.position.size(); ++k) {
    double d2 = 0.0;
    for (size_t d = 0; d < 3; ++d) {
      d2 += std::pow(r.v2.position[k][d] - r.v1.position[k][d], 2);
    }
    moved = std::max(moved, std::sqrt(d2));
  }
  EXPECT_GT(moved, 0.005);
  std::printf("round trip across the veth in %.1f s wall: push moved the flange %.1f mm, the "
              "refinement moved the reference up to %.1f mm\n",
              r.wall_s, r.push_displacement * 1e3, moved * 1e3);
  RecordProperty("wall_s", std::to_string(r.wall_s));
  for (Child* c : {&learner_, &controller_, &sim_}) {
    EXPECT_TRUE(c->stop()) << logs();
    EXPECT_TRUE(c->exitedWith(0)) << logs();
  }
}

TEST_F(MultiHost, Ttl0StaysOnOneHostTtl1CrossesTheLink) {
  // A logger on the learning PC; the robot PC publishes the same probe with ttl=0, then ttl=1.
  Child logger;
  const std::string log = dir_ + "/probe.lcmlog";
  logger.start("lcm-logger",
               {"/usr/bin/lcm-logger", "-f", "-q", std::string("--lcm-url=") + kLanUrl,
                "--channel=KITT_PROBE.*", log},
               dir_ + "/logger.log", {.lcm_url = kLanUrl, .netns_fd = learning_pc_.netnsFd()});
  lcm::LCM ttl0("udpm://239.255.76.67:7667?ttl=0");
  ASSERT_TRUE(ttl0.good());
  // The logger is listening once a ttl=1 warm-up probe shows in its file.
  const char byte = 1;
  ASSERT_TRUE(waitFor(*lcm_, [&] {
    lcm_->publish("KITT_PROBE_WARMUP", &byte, 1);
    std::error_code ec;
    return fs::file_size(log, ec) > 0 && !ec;
  }, 20.0, [&] { return !logger.running(); })) << logger.output();
  for (int i = 0; i < 20; ++i) ttl0.publish("KITT_PROBE_TTL0", &byte, 1);
  for (int i = 0; i < 20; ++i) lcm_->publish("KITT_PROBE_TTL1", &byte, 1);
  // All ttl=1 probes reached the log: everything sent before them had its chance. (lcm-logger
  // flushes its file only when an event comes, at most every 100 ms: keep it ticking.)
  std::map<std::string, int> seen;
  ASSERT_TRUE(waitFor(*lcm_, [&] {
    lcm_->publish("KITT_PROBE_TICK", &byte, 1);
    lcm::LogFile f(log, "r");
    seen.clear();
    for (const lcm::LogEvent* e = f.readNextEvent(); e != nullptr; e = f.readNextEvent()) {
      ++seen[e->channel];
    }
    return seen["KITT_PROBE_TTL1"] == 20;
  }, 20.0)) << "warm-up " << seen["KITT_PROBE_WARMUP"] << ", ttl0 " << seen["KITT_PROBE_TTL0"]
            << ", ttl1 " << seen["KITT_PROBE_TTL1"] << "\n" << logger.output();
  EXPECT_TRUE(logger.stop());
  lcm::LogFile f(log, "r");
  int ttl0_seen = 0;
  int ttl1_seen = 0;
  for (const lcm::LogEvent* e = f.readNextEvent(); e != nullptr; e = f.readNextEvent()) {
    ttl0_seen += e->channel == "KITT_PROBE_TTL0" ? 1 : 0;
    ttl1_seen += e->channel == "KITT_PROBE_TTL1" ? 1 : 0;
  }
  EXPECT_EQ(ttl0_seen, 0);
  EXPECT_EQ(ttl1_seen, 20);
}

}  // namespace
}  // namespace kitt::faults
