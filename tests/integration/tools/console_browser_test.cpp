// kitt-console's page in Debian's headless chromium (WebGL through SwiftShader), driven by
// console_browser_check.cjs (puppeteer-core): with LWR_STATUS and TTC_STATUS fed to the console,
// the page's 3-D model shows the fed joint angles, the contact link highlighted and the f_e arrow
// at the contact point along the force, the obstacle panel the nearest link of a SIM_WORLD, and
// the page reports the fed utime, with no console errors; with nothing fed, the same check fails. udpm in a private network namespace (root, as in CI).

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "console_test_util.hpp"
#include "kitt/sim_world_t.hpp"
#include "kitt/ttc_status_t.hpp"

namespace {

using kitt::test::ConsoleProcess;
using nlohmann::json;

constexpr int kPort = 8765;  // free: the namespace is this test's own
constexpr int64_t kUtime = 4242000;

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? v : "";
}

// Runs the browser check against the console; its exit code and output.
kitt::harness::CommandResult browserCheck(const ConsoleProcess& console,
                                          const std::vector<double>& q, const json& contact,
                                          int timeout_ms, const std::string& screenshot) {
  const std::string command = env("KITT_NODE") + " " + env("KITT_CONSOLE_BROWSER_CHECK") + " " +
                              console.url() + " " + std::to_string(kUtime) + " '" +
                              json(q).dump() + "' '" + contact.dump() + "' " +
                              std::to_string(timeout_ms) + " " + screenshot + " 2>&1";
  return kitt::harness::runCommand(command);
}

class ConsoleBrowser : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_FALSE(env("KITT_NODE").empty()) << "KITT_NODE is not set (CMake sets it)";
    std::string why;
    ASSERT_TRUE(kitt::harness::enterPrivateNetwork(&why)) << why;
    lcm_ = std::make_unique<lcm::LCM>(kitt::harness::kLoopbackUrl);
    ASSERT_TRUE(lcm_->good());
  }
  std::unique_ptr<lcm::LCM> lcm_;
  // Within the joint limits (urdf-loader clamps to them).
  const std::vector<double> q_ = {0.3, 0.85, -0.2, -1.6, 0.15, 0.7, -0.4};
};

// A controller state with a contact on link_4 (world frame).
kitt::ttc_status_t contactStatus() {
  kitt::ttc_status_t t{};
  t.utime = kUtime;
  t.mode = kitt::ttc_status_t::MODE_EXECUTE;
  t.num_stacks = 2;
  t.stack_names = {"[Tee]", "[Tic,Tee]"};
  t.weights = {0.25, 0.75};
  t.force_external[0] = 3.0;
  t.force_external[2] = -12.0;
  t.force_norm = std::hypot(3.0, 12.0);
  t.contact_link = "link_4";
  t.contact_point[0] = -0.3;
  t.contact_point[1] = 0.1;
  t.contact_point[2] = 0.6;
  return t;
}

// One obstacle, two links: link_2 is the nearer, 0.12 m.
kitt::sim_world_t world() {
  kitt::sim_world_t w{};
  w.utime = kUtime;
  kitt::sim_obstacle_t o{};
  o.name = "box";
  o.kind = kitt::sim_obstacle_t::KIND_SPHERE;
  o.p0[0] = o.p1[0] = 0.5;
  o.p0[2] = o.p1[2] = 0.5;
  o.radius = 0.1;
  w.num_obstacles = 1;
  w.obstacles = {o};
  w.num_links = 2;
  w.link_names = {"link_1", "link_2"};
  w.num_distances = 2;
  w.link_obstacle_distance = {0.30, 0.12};
  return w;
}

TEST_F(ConsoleBrowser, TheModelShowsTheFedJointAnglesAndContact) {
  ConsoleProcess console(kitt::harness::kLoopbackUrl, kPort, "console_browser.log");
  ASSERT_TRUE(console.waitReady(*lcm_, 20.0)) << console.child().output();
  // The status, again and again (udpm may drop one) while the browser check runs; 100 Hz.
  std::atomic<bool> stop{false};
  std::thread feeder([&] {
    lcm::LCM lcm(kitt::harness::kLoopbackUrl);
    const kitt::lwr_status_t s = kitt::test::lwrStatus(kUtime, q_);
    const kitt::ttc_status_t t = contactStatus();
    const kitt::sim_world_t w = world();
    while (!stop.load()) {
      lcm.publish("LWR_STATUS", &s);
      lcm.publish("TTC_STATUS", &t);
      lcm.publish("SIM_WORLD", &w);
      lcm.handleTimeout(10);  // the pacing: nothing arrives on this bus for the feeder
    }
  });
  const std::string shot = std::string(::testing::TempDir()) + "/console_browser.png";
  const kitt::ttc_status_t t = contactStatus();
  const json contact = {{"link", t.contact_link},
                        {"force", {t.force_external[0], t.force_external[1], t.force_external[2]}},
                        {"point", {t.contact_point[0], t.contact_point[1], t.contact_point[2]}},
                        {"worldText", "boxlink_2 0.120 m"}};
  const auto r = browserCheck(console, q_, contact, 60000, shot);
  stop.store(true);
  feeder.join();
  EXPECT_EQ(r.exit_code, 0) << r.output << "\n" << console.child().output();
  EXPECT_NE(r.output.find("OK: utime 4242000"), std::string::npos) << r.output;
}

TEST_F(ConsoleBrowser, TheCheckFailsWhenTheConsoleSendsNoStatus) {
  ConsoleProcess console(kitt::harness::kLoopbackUrl, kPort, "console_browser_empty.log");
  ASSERT_TRUE(console.waitReady(*lcm_, 20.0)) << console.child().output();
  const auto r = browserCheck(console, q_, nullptr, 2000, "");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("FAIL: the page did not show utime 4242000"), std::string::npos)
      << r.output;
}

}  // namespace
