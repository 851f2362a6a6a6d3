// kitt-console in a real browser against the real processes: kitt-sim (free-running, --rate 1),
// kitt-controller and kitt-console over udpm in a private network namespace (root, as in CI;
// the set-up of the kitt-teach process tests, teach_process.hpp), the page in Debian's headless
// chromium driven by console_browser_panel.cjs (live):
//  - TEACH clicked in the panel: the controller takes it (shown TAKEN, the page in mode TEACH)
//    and no f_e arrow is shown;
//  - a SIM_PUSH on link_7 (the simulator's hand; nothing fed to the console): the f_e arrow is
//    shown on link_7, highlighted, at the controller's contact point and along the push; the
//    controller's TTC_STATUS named link_7 during the push;
//  - STOP clicked: kitt-controller takes the console's STOP (its TEACH_REPLY on the bus, TAKEN,
//    for that command's sequence), the page shows the reply and mode IDLE.
// Every wait is a deadline on the bus, the page script's output or a child's exit; no sleep.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "console_test_util.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/teach_reply_t.hpp"
#include "kitt/ttc_status_t.hpp"
#include "kitt/test/teach_process.hpp"

namespace kitt::teach {
namespace {

using test_process::TeachProcess;
using Ttc = kitt::ttc_status_t;

constexpr int kPort = 8767;  // free: the namespace is this test's own
constexpr double kPushN = 20.0;      // N along +y (world): well above the arrow's 0.5 N
constexpr double kPushS = 1.5;       // s of robot time
constexpr int kPageTimeoutMs = 60000;  // per step of the page script once it loaded (a loaded machine)
constexpr int kPageLoadMs = 180000;    // chromium's start, the page's load: each (browser.cjs, kLoadTimeout)

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? v : "";
}

// The STOP commands on the bus and the controller's replies to them.
struct StopLog {
  std::vector<int64_t> stops;  ///< sequences of STOP on TEACH_COMMAND
  std::vector<int64_t> taken;  ///< sequences of the controller's TAKEN replies
  std::vector<std::string> contact_links;  ///< contact links of TTC_STATUS above 5 N
  void onCommand(const lcm::ReceiveBuffer*, const std::string&, const kitt::teach_command_t* c) {
    if (c->command == kitt::teach_command_t::STOP) stops.push_back(c->sequence);
  }
  void onReply(const lcm::ReceiveBuffer*, const std::string&, const kitt::teach_reply_t* r) {
    if (r->receiver == "controller" && r->result == kitt::teach_reply_t::TAKEN) {
      taken.push_back(r->sequence);
    }
  }
  void onTtc(const lcm::ReceiveBuffer*, const std::string&, const Ttc* t) {
    if (t->force_norm > 5.0 && (contact_links.empty() || contact_links.back() != t->contact_link)) {
      contact_links.push_back(t->contact_link);
    }
  }
};

TEST_F(TeachProcess, ConsoleShowsThePushAndTheControllerTakesItsStop) {
  ASSERT_FALSE(env("KITT_NODE").empty()) << "KITT_NODE is not set (CMake sets it)";
  ASSERT_NO_FATAL_FAILURE(startSim());
  ASSERT_NO_FATAL_FAILURE(startController());
  kitt::test::ConsoleProcess console(url_, kPort, "console_live.log");
  ASSERT_TRUE(console.waitReady(*lcm_, 30.0)) << console.child().output();
  StopLog log;
  lcm_->subscribe(channels::kTeachCommand, &StopLog::onCommand, &log);
  lcm_->subscribe(channels::kTeachReply, &StopLog::onReply, &log);
  lcm_->subscribe(channels::kTtcStatus, &StopLog::onTtc, &log);

  harness::Child page;
  const std::string shot = dir_ + "/console_live.png";
  page.start("console_browser_panel",
             {env("KITT_NODE"), env("KITT_CONSOLE_BROWSER_PANEL"), console.url(), "live", "link_7",
              "[0," + std::to_string(kPushN) + ",0]", std::to_string(kPageTimeoutMs), shot},
             dir_ + "/page.log");
  const auto said = [&](const std::string& what) {
    return page.output().find(what) != std::string::npos;
  };
  const auto ended = [&] { return !page.running(); };
  // The page took TEACH through the controller and shows no arrow.
  waitFor([&] { return said("READY") || ended(); }, (2.0 * kPageLoadMs + 2.0 * kPageTimeoutMs) / 1000.0);
  ASSERT_TRUE(said("READY")) << page.output() << "\n" << logs() << console.child().output();
  EXPECT_EQ(bus_->ttc.mode, Ttc::MODE_TEACH);
  // TEACH tares first (controller/README.md, "Tare"): the hand waits until it is done.
  ASSERT_TRUE(waitFor([&] { return !bus_->ttc.taring; }, 10.0)) << logs();

  // The push, resent (a datagram may be lost) until the page has shown the arrow.
  kitt::sim_push_t push{};
  push.link = "link_7";
  push.force[1] = kPushN;
  push.duration = kPushS;
  for (int attempt = 0; attempt < 5 && !said("ARROW") && !ended(); ++attempt) {
    push.utime = bus_->ttc.utime;
    lcm_->publish(channels::kSimPush, &push);
    const int64_t until = bus_->ttc.utime + static_cast<int64_t>(2.0 * kPushS * 1e6);
    waitFor([&] { return said("ARROW") || ended() || bus_->ttc.utime > until; }, 20.0);
  }
  ASSERT_TRUE(waitFor(ended, 2.0 * kPageTimeoutMs / 1000.0)) << page.output();
  std::printf("%s", page.output().c_str());
  EXPECT_TRUE(page.exitedWith(0)) << page.describeExit() << "\n" << page.output() << "\n"
                                  << console.child().output();
  EXPECT_TRUE(said("ARROW")) << page.output();
  EXPECT_TRUE(said("OK: ")) << page.output();
  // The controller named link_7 while the push was felt.
  bool link7 = false;
  std::string links;
  for (const std::string& l : log.contact_links) {
    link7 = link7 || l == "link_7";
    links += l + " ";
  }
  EXPECT_TRUE(link7) << "contact links above 5 N: " << links;
  // The console's STOP reached the real controller, which took it and is IDLE.
  ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode == Ttc::MODE_IDLE; }, 10.0))
      << "mode " << static_cast<int>(bus_->ttc.mode) << "\n" << logs();
  ASSERT_FALSE(log.stops.empty()) << "no STOP on TEACH_COMMAND";
  // The reply may still wait in this process's queue when the mode already reads IDLE (the
  // monitor has its own thread): wait for it (a deadline), do not look once.
  const auto stop_taken = [&] {
    for (int64_t s : log.taken) {
      if (s == log.stops.front()) return true;
    }
    return false;
  };
  EXPECT_TRUE(waitFor(stop_taken, 10.0)) << "the controller did not take STOP " << log.stops.front();
}

}  // namespace
}  // namespace kitt::teach
