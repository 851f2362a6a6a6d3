// kitt-console's page in Debian's headless chromium (WebGL through SwiftShader), driven by
// console_browser_check.cjs (puppeteer-core): with LWR_STATUS and TTC_STATUS fed to the console,
// the page's 3-D model shows the fed joint angles, the contact link highlighted and the f_e arrow
// at the contact point along the force, the obstacle panel the nearest link of a SIM_WORLD, and
// the page reports the fed utime, with no console errors; with nothing fed, the same check fails.
// The operator panel (console_browser_panel.cjs) against a receiver on the bus: STOP (button,
// Space, Esc) taken and shown, a refusal shown with its reason, a parameter out of its limits
// not sent. The model follows a 1 kHz LWR_STATUS: a step of joint 1 is drawn within 100 ms of
// its publish. udpm in a private network namespace (root, as in CI).

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "console_test_util.hpp"
#include "kitt/codec/teach_reply.hpp"
#include "kitt/sim_world_t.hpp"
#include "kitt/teach_command_t.hpp"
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
  // The simulated gripper holds a part; one was put down before.
  w.gripper_closed = true;
  w.part_present = true;
  w.part_held = true;
  w.part_position[0] = 0.3;
  w.part_position[1] = -0.2;
  w.part_position[2] = 0.4;
  w.parts_placed = 1;
  w.last_placed[0] = -0.5;
  w.last_placed[2] = 0.03;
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
                        {"worldText", "boxlink_2 0.120 m"},
                        {"part", {{"position", {0.3, -0.2, 0.4}},
                                  {"held", true},
                                  {"placed", {-0.5, 0.0, 0.03}}}}};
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

// The commands a fake controller on the bus took and refused; it answers as the controller does
// (codec/teach_reply.hpp: a resend gets the same reply): STOP taken, EXECUTE of "nope" refused,
// anything else taken.
struct FakeController {
  std::mutex mutex;
  std::vector<kitt::teach_command_t> commands;  // first sends only
  kitt::codec::ReplyLog log;
};

kitt::harness::CommandResult panelCheck(const ConsoleProcess& console, const std::string& args) {
  return kitt::harness::runCommand(env("KITT_NODE") + " " + env("KITT_CONSOLE_BROWSER_PANEL") +
                                   " " + console.url() + " " + args + " 2>&1");
}

TEST_F(ConsoleBrowser, StopIsTakenAndShownARefusalShowsItsReason) {
  ConsoleProcess console(kitt::harness::kLoopbackUrl, kPort, "console_panel.log");
  ASSERT_TRUE(console.waitReady(*lcm_, 20.0)) << console.child().output();
  FakeController fake;
  std::atomic<bool> stop{false};
  std::thread controller([&] {
    lcm::LCM lcm(kitt::harness::kLoopbackUrl);
    std::pair<FakeController*, lcm::LCM*> ctx{&fake, &lcm};
    lcm.subscribeFunction(
        "TEACH_COMMAND",
        +[](const lcm::ReceiveBuffer* rbuf, const std::string&, std::pair<FakeController*, lcm::LCM*>* peer) {
          kitt::teach_command_t c;
          if (c.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
          FakeController& f = *peer->first;
          const std::lock_guard<std::mutex> lock(f.mutex);
          const kitt::teach_reply_t* again = f.log.find(c);
          kitt::teach_reply_t reply;
          if (again != nullptr) {
            reply = *again;
          } else {
            f.commands.push_back(c);
            const bool refuse = c.command == kitt::teach_command_t::EXECUTE && c.primitive == "nope";
            reply = kitt::codec::makeReply(
                c, "controller", refuse ? kitt::teach_reply_t::REFUSED : kitt::teach_reply_t::TAKEN,
                refuse ? "unknown primitive 'nope'" : "holding", kUtime);
            f.log.add(c, reply);
          }
          peer->second->publish("TEACH_REPLY", &reply);
        },
        &ctx);
    const kitt::lwr_status_t s = kitt::test::lwrStatus(kUtime, q_);
    while (!stop.load()) {
      lcm.publish("LWR_STATUS", &s);
      lcm.handleTimeout(10);
    }
  });
  const std::string shot = std::string(::testing::TempDir()) + "/console_panel.png";
  const auto r = panelCheck(console, "operator 30000 " + shot);
  stop.store(true);
  controller.join();
  EXPECT_EQ(r.exit_code, 0) << r.output << "\n" << console.child().output();
  EXPECT_EQ(r.output.rfind("OK: ", 0), 0u) << r.output;
  const std::lock_guard<std::mutex> lock(fake.mutex);
  int stops = 0;
  int refused = 0;
  for (const kitt::teach_command_t& c : fake.commands) {
    stops += c.command == kitt::teach_command_t::STOP ? 1 : 0;
    refused += c.command == kitt::teach_command_t::EXECUTE && c.primitive == "nope" ? 1 : 0;
    EXPECT_NE(c.command, kitt::teach_command_t::SET_PARAMS) << "fi = -1 reached the bus";
  }
  EXPECT_EQ(stops, 3);  // button, Space, Esc (Space in the text field typed)
  EXPECT_EQ(refused, 1);
}

// Steps of joint 1 in a 1 kHz LWR_STATUS: the lag from a step's publish to the first draw of
// its value on the page. Each step is a value never published before, so only a draw of that
// step can match it, and the lag is positive (the page's wall clock and the test's agree).
// The bound, the 100 ms, is on the median of the steps: it is made of at most one frame
// period of the bridge (60 Hz, 16.7 ms) plus half a tick, the WebSocket, the page's next
// animation frame (16.7 ms) and the draw (SwiftShader, on the CPU); medians measured 32–96 ms at
// load average 5–9 (single steps from 5 ms). Single steps wait for the CPU where other processes hold both cores
// (measured up to 380 ms with four compilers running): each must come within kWorstBound. At
// load average 10–14 on the 2 cores the median itself reached 190–480 ms (the check fails there).
TEST_F(ConsoleBrowser, TheModelFollowsTheStatusWithin100Ms) {
  ConsoleProcess console(kitt::harness::kLoopbackUrl, kPort, "console_follow.log");
  ASSERT_TRUE(console.waitReady(*lcm_, 20.0)) << console.child().output();
  constexpr int kSteps = 10;
  constexpr double kLagBound = 100.0;    // ms, the median
  constexpr double kWorstBound = 1000.0; // ms, every step (a stalled stream fails)
  struct Step {
    double q0;
    double wall_ms;  // system clock, ms since 1970, at its first publish
  };
  std::mutex mutex;
  std::vector<Step> steps;
  std::atomic<bool> stop{false};
  std::thread feeder([&] {
    using Clock = std::chrono::steady_clock;
    lcm::LCM lcm(kitt::harness::kLoopbackUrl);
    std::vector<double> q = q_;
    int64_t utime = kUtime;
    const auto start = Clock::now();
    auto next = start;
    int step = 0;
    while (!stop.load()) {
      // A new value of joint 1 every 400 ms (25 frames of the bridge at 60 Hz).
      const int due = static_cast<int>((Clock::now() - start) / std::chrono::milliseconds(400));
      if (due > step) {
        step = due;
        q[0] = 0.3 + 0.01 * step;
        const double wall = std::chrono::duration<double, std::milli>(
                                std::chrono::system_clock::now().time_since_epoch()).count();
        const std::lock_guard<std::mutex> lock(mutex);
        steps.push_back({q[0], wall});
      }
      utime += 1000;
      const kitt::lwr_status_t s = kitt::test::lwrStatus(utime, q);
      lcm.publish("LWR_STATUS", &s);
      // 1 kHz: the next publish 1 ms later (the wait handles the feeder's own empty bus).
      next += std::chrono::milliseconds(1);
      const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(next - Clock::now()).count();
      if (wait > 0) lcm.handleTimeout(static_cast<int>(wait));
      else next = Clock::now();  // behind: no burst to catch up
    }
  });
  const auto r = panelCheck(console, "follow " + std::to_string(kSteps) + " 30000");
  stop.store(true);
  feeder.join();
  ASSERT_EQ(r.exit_code, 0) << r.output << "\n" << console.child().output();
  const size_t at = r.output.find("DRAWN: ");
  ASSERT_NE(at, std::string::npos) << r.output;
  const json drawn = json::parse(r.output.substr(at + 7), nullptr, false);
  ASSERT_TRUE(drawn.is_array()) << r.output;
  std::vector<double> lags;
  std::ostringstream report;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    for (const Step& st : steps) {
      // The first draw of this step's value (the page's list starts after the robot loaded: a
      // step before that is not judged).
      for (const json& d : drawn) {
        if (std::abs(d["q"][0].get<double>() - st.q0) < 1e-12) {
          const double lag = d["wall_ms"].get<double>() - st.wall_ms;
          if (&d != &drawn[0]) lags.push_back(lag);
          report << st.q0 << ": " << lag << " ms (frame arrived after "
                 << d["recv_ms"].get<double>() - st.wall_ms << " ms)\n";
          break;
        }
      }
    }
  }
  ASSERT_GE(lags.size(), static_cast<size_t>(kSteps - 2)) << report.str() << r.output;
  std::vector<double> sorted = lags;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  std::cout << "follow lag: " << lags.size() << " steps, median " << median << " ms, worst "
            << sorted.back() << " ms\n" << report.str();
  EXPECT_LE(median, kLagBound) << report.str();
  for (double lag : lags) {
    EXPECT_GT(lag, 0.0) << report.str();
    EXPECT_LE(lag, kWorstBound) << report.str();
  }
}

}  // namespace
