// `kitt-session --console PORT` (what `./kitt demo --console` runs): a short session (teach mode,
// then a simulated hand pulls the flange along a path) with kitt-console on the session's relay.
// While it runs, GET /api/state gives the robot's clock and, during the pull, the controller's
// contact (link and ||f_e||, what the page's arrow shows), and a WebSocket client gets the hello
// and state frames; the session ends with exit 0 and takes the console with it (the port no
// longer answers). In a private network namespace (root), so the port and the relay are this
// test's own. (No browser here: the gated lockstep session runs as fast as the CPU allows, and
// the page in a browser is tested on its own in tools_console_browser_test.)

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "console_test_util.hpp"

namespace {

namespace fs = std::filesystem;
using kitt::test::apiState;
using nlohmann::json;

constexpr int kPort = 8766;

struct WsCount {
  std::atomic<int> hello{0};
  std::atomic<int> states{0};
};
int onWsData(mg_connection* /*conn*/, int bits, char* data, size_t len, void* user) {
  if ((bits & 0x0f) != MG_WEBSOCKET_OPCODE_TEXT) return 1;
  const json m = json::parse(data, data + len, nullptr, false);
  auto* count = static_cast<WsCount*>(user);
  if (m.is_object() && m.value("type", "") == "hello") count->hello.fetch_add(1);
  if (m.is_object() && m.value("type", "") == "state") count->states.fetch_add(1);
  return 1;
}
void onWsClose(const mg_connection* /*conn*/, void* /*user*/) {}

TEST(ConsoleSession, TheConsoleWatchesTheSessionAndEndsWithIt) {
  std::string why;
  ASSERT_TRUE(kitt::harness::enterPrivateNetwork(&why)) << why;
  const fs::path dir = fs::path(::testing::TempDir()) / "console_session";
  fs::remove_all(dir);
  fs::create_directories(dir);
  // The hand takes the flange 1 s after the start and moves it up and back, three times, in
  // teach mode: 32 s of simulated time (the gated lockstep sim runs it in 10-35 s of wall time).
  const fs::path sim = dir / "sim_pull.yaml";
  std::ofstream(sim) << "interactions:\n"
                        "  - name: pull\n"
                        "    link: link_7\n"
                        "    start: {time: 1.0}\n"
                        "    pull:\n"
                        "      path:\n"
                        "        - {t: 0.0, p: start}\n"
                        "        - {t: 5.0, p: [-0.45, -0.20, 0.25]}\n"
                        "        - {t: 10.0, p: [-0.45, -0.20, 0.05]}\n"
                        "        - {t: 15.0, p: [-0.45, -0.20, 0.25]}\n"
                        "        - {t: 20.0, p: [-0.45, -0.20, 0.05]}\n"
                        "        - {t: 25.0, p: [-0.45, -0.20, 0.25]}\n"
                        "        - {t: 30.0, p: [-0.45, -0.20, 0.05]}\n"
                        "    stiffness: 1000\n"
                        "    damping: 40\n"
                        "    force: {initial: 10, max: 40, rate: 20}\n"
                        "    end: {tolerance: 0.005, duration: 32.0}\n";
  const fs::path scenario = dir / "console_pull.yaml";
  std::ofstream(scenario) << "name: console-pull\n"
                             "description: teach mode and one pull of the flange, for the console\n"
                             "sim: [--config, scenarios/robot_task.yaml, --scenario, " << sim.string() << "]\n"
                             "controller: [--config, scenarios/controller_task.yaml]\n"
                             "phases:\n"
                             "  - name: teach mode\n"
                             "    send: [{command: TEACH}]\n"
                             "    until: {controller_mode: TEACH}\n"
                             "    timeout: 30\n"
                             "  - name: the pull\n"
                             "    until: {human_idle: true}\n"
                             "    timeout: 60\n";
  kitt::harness::Child session;
  session.start("kitt-session",
                {kitt::test::binDir() + "/kitt-session", "--console", std::to_string(kPort),
                 "--run-dir", (dir / "run").string(), scenario.string()},
                (dir / "session.log").string());
  // /api/state until it has shown the robot's clock and a contact of the pull; the wait between
  // two requests is the session's own end (waitExit), which must not come first.
  json state;
  bool clock = false;
  json contact;
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!clock && std::chrono::steady_clock::now() < deadline && !session.waitExit(0.05)) {
    state = apiState(kPort);
    clock = state.is_object() && state["utime"].get<int64_t>() > 0;
  }
  ASSERT_TRUE(clock) << state.dump() << "\n" << session.output();
  EXPECT_EQ(state["joint_position"].size(), 7u);
  // A browser's WebSocket: the hello, then state frames of the session.
  WsCount ws_count;
  char error[256] = {0};
  mg_connection* ws = mg_connect_websocket_client("127.0.0.1", kPort, 0, error, sizeof(error),
                                                  "/ws", nullptr, onWsData, onWsClose, &ws_count);
  EXPECT_NE(ws, nullptr) << error;
  // The contacts shown (link -> count) until the flange's: the estimate may name a neighbouring
  // link at the onset of a pull.
  std::map<std::string, int> links;
  deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (links.count("link_7") == 0 && std::chrono::steady_clock::now() < deadline &&
         !session.waitExit(0.02)) {
    state = apiState(kPort);
    if (!state.is_object() || !state["controller"].is_object()) continue;
    const json& c = state["controller"];
    // The page draws the arrow above 0.5 N (web/src/scene.js kForceShown).
    if (!c.value("contact_link", std::string()).empty() && c.value("force_norm", 0.0) > 0.5) {
      ++links[c["contact_link"].get<std::string>()];
      contact = c;
    }
  }
  EXPECT_EQ(links.count("link_7"), 1u) << "the pull's contact was not shown\n" << json(links).dump()
                                       << "\n" << state.dump();
  if (!contact.is_null()) {
    EXPECT_EQ(contact["mode"], "TEACH");
  }
  if (ws != nullptr) mg_close_connection(ws);
  EXPECT_EQ(ws_count.hello.load(), 1);
  EXPECT_GT(ws_count.states.load(), 10);  // 60 Hz for seconds

  // The session ends by itself (its phases' timeouts: 90 s; 180 s on a loaded machine).
  ASSERT_TRUE(session.waitExit(180.0)) << session.output();
  EXPECT_TRUE(session.exitedWith(0)) << session.describeExit() << "\n" << session.output();
  EXPECT_NE(session.output().find("kitt-console at http://127.0.0.1:" + std::to_string(kPort)),
            std::string::npos) << session.output();
  EXPECT_EQ(kitt::test::httpGet(kPort, "/api/state").status, -1) << "the console outlived the session";
  EXPECT_TRUE(fs::exists(dir / "run" / "kitt-console.log"));
}

}  // namespace
