// kitt-console as a process on a udpm bus in a private network namespace (loopback only; root):
// GET /api/state gives the utime and joint positions of the LWR_STATUS fed to it; the WebSocket
// stream says hello, then sends the state; bad bus messages and garbage from a browser are
// counted and change nothing; STOP from a browser is published on TEACH_COMMAND; a missing URDF
// and a port in use end it with one line and exit 1.

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "console_test_util.hpp"
#include "kitt/teach_command_t.hpp"

namespace {

using kitt::test::apiState;
using kitt::test::ConsoleProcess;
using kitt::test::lwrStatus;
using kitt::test::pollUntil;
using nlohmann::json;

constexpr int kPort = 8765;  // free: the namespace is this test's own

std::vector<double> jointsFor(int k) {
  std::vector<double> q(7);
  for (size_t j = 0; j < 7; ++j) q[j] = 0.01 * k + 0.1 * static_cast<double>(j) - 0.3;
  return q;
}

class ConsoleExecutable : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    ASSERT_TRUE(kitt::harness::enterPrivateNetwork(&why)) << why;
    lcm_ = std::make_unique<lcm::LCM>(kitt::harness::kLoopbackUrl);
    ASSERT_TRUE(lcm_->good());
  }
  std::unique_ptr<lcm::LCM> lcm_;
};

TEST_F(ConsoleExecutable, ApiStateGivesTheFedStatus) {
  ConsoleProcess console(kitt::harness::kLoopbackUrl, kPort, "console_api_state.log");
  ASSERT_TRUE(console.waitReady(*lcm_, 20.0)) << console.child().output();
  const json before = apiState(kPort);
  EXPECT_EQ(before["utime"], -1);
  EXPECT_TRUE(before["joint_position"].empty());

  std::set<int64_t> fed;
  for (int k = 1; k <= 20; ++k) {
    const kitt::lwr_status_t s = lwrStatus(1000 * k, jointsFor(k));
    lcm_->publish("LWR_STATUS", &s);
    fed.insert(s.utime);
  }
  // The last status again until the console shows it (udpm may drop a datagram).
  const kitt::lwr_status_t last = lwrStatus(20000, jointsFor(20));
  json state;
  std::set<int64_t> seen;
  const bool shown = pollUntil(*lcm_, 10.0, [&] {
    lcm_->publish("LWR_STATUS", &last);
    state = apiState(kPort);
    if (state.is_null()) return false;
    seen.insert(state["utime"].get<int64_t>());
    return state["utime"] == last.utime;
  });
  ASSERT_TRUE(shown) << state.dump() << "\n" << console.child().output();
  ASSERT_EQ(state["joint_position"].size(), 7u);
  for (size_t j = 0; j < 7; ++j) {
    EXPECT_EQ(state["joint_position"][j].get<double>(), last.joint_position_measured[j]) << j;
  }
  EXPECT_EQ(state["joint_names"][0], "joint_a1");
  // Every utime it ever showed is one that was fed (or none yet).
  for (int64_t u : seen) EXPECT_TRUE(u == -1 || fed.count(u) == 1) << u;
  EXPECT_GE(state["counters"]["decoded"]["LWR_STATUS"].get<int64_t>(), 1);
  EXPECT_TRUE(console.child().running());
}

// The WebSocket client's side of the test: what the console sent.
struct WsInbox {
  std::mutex mutex;
  std::vector<json> messages;
};

int onWsData(mg_connection* /*conn*/, int bits, char* data, size_t len, void* user) {
  auto* inbox = static_cast<WsInbox*>(user);
  if ((bits & 0x0f) == MG_WEBSOCKET_OPCODE_TEXT) {
    const std::lock_guard<std::mutex> lock(inbox->mutex);
    inbox->messages.push_back(json::parse(data, data + len, nullptr, false));
  }
  return 1;
}
void onWsClose(const mg_connection* /*conn*/, void* /*user*/) {}

TEST_F(ConsoleExecutable, StreamsOverWebSocketAndCountsBadInput) {
  ConsoleProcess console(kitt::harness::kLoopbackUrl, kPort, "console_bad_input.log");
  ASSERT_TRUE(console.waitReady(*lcm_, 20.0)) << console.child().output();
  WsInbox inbox;
  char error[256] = {0};
  mg_connection* ws = mg_connect_websocket_client("127.0.0.1", kPort, 0, error, sizeof(error),
                                                  "/ws", nullptr, onWsData, onWsClose, &inbox);
  ASSERT_NE(ws, nullptr) << error;

  std::atomic<int> stops{0};
  auto* sub = lcm_->subscribeFunction(
      "TEACH_COMMAND",
      +[](const lcm::ReceiveBuffer* rbuf, const std::string&, std::atomic<int>* n) {
        kitt::teach_command_t m;
        if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) > 0 &&
            m.command == kitt::teach_command_t::STOP) {
          n->fetch_add(1);
        }
      },
      &stops);

  const kitt::lwr_status_t good = lwrStatus(5000, jointsFor(5));
  const kitt::lwr_status_t six = lwrStatus(6000, std::vector<double>(6, 0.0));
  const std::vector<uint8_t> garbage = {0xde, 0xad, 0xbe, 0xef, 1, 2, 3};
  json state;
  auto rejected = [&] { return state["counters"]["rejected"].value("LWR_STATUS", int64_t{0}); };
  // One kind of message at a time (the console keeps only the latest state message of a
  // channel): the good status until shown, then a 6-joint status and then garbage, each until
  // the console has rejected it.
  ASSERT_TRUE(pollUntil(*lcm_, 10.0, [&] {
    lcm_->publish("LWR_STATUS", &good);
    state = apiState(kPort);
    return !state.is_null() && state["utime"] == good.utime;
  })) << state.dump() << "\n" << console.child().output();
  ASSERT_TRUE(pollUntil(*lcm_, 10.0, [&] {
    lcm_->publish("LWR_STATUS", &six);
    state = apiState(kPort);
    return !state.is_null() && rejected() >= 1;
  })) << state.dump();
  const int64_t after_six = rejected();
  ASSERT_TRUE(pollUntil(*lcm_, 10.0, [&] {
    lcm_->publish("LWR_STATUS", garbage.data(), static_cast<unsigned>(garbage.size()));
    state = apiState(kPort);
    return !state.is_null() && rejected() > after_six;
  })) << state.dump();
  EXPECT_EQ(state["utime"], good.utime);  // neither changed the state
  EXPECT_EQ(state["joint_position"][3].get<double>(), good.joint_position_measured[3]);

  // Garbage from a browser: counted, ignored; STOP: published on TEACH_COMMAND.
  const std::string text = "not json";
  const std::string wrong = R"({"command": "FORMAT_DISK"})";
  const char binary[] = {0x00, 0x7f, 0x10};
  ASSERT_GT(mg_websocket_client_write(ws, MG_WEBSOCKET_OPCODE_TEXT, text.data(), text.size()), 0);
  ASSERT_GT(mg_websocket_client_write(ws, MG_WEBSOCKET_OPCODE_TEXT, wrong.data(), wrong.size()), 0);
  ASSERT_GT(mg_websocket_client_write(ws, MG_WEBSOCKET_OPCODE_BINARY, binary, sizeof(binary)), 0);
  const std::string stop = R"({"command": "STOP"})";
  ASSERT_GT(mg_websocket_client_write(ws, MG_WEBSOCKET_OPCODE_TEXT, stop.data(), stop.size()), 0);
  // Not JSON and binary: garbage, counted; a command the parser does not know: not sent, its
  // reason sent back; STOP: published (and resent: no receiver answers here) until it is
  // reported unanswered.
  const bool stopped = pollUntil(*lcm_, 10.0, [&] {
    state = apiState(kPort);
    return stops.load() >= 1 && !state.is_null() && state["counters"]["ws_rejected"] == 2 &&
           state["counters"]["commands_invalid"] == 1;
  });
  EXPECT_TRUE(stopped) << "STOP messages seen: " << stops.load() << "\n" << state.dump();
  EXPECT_GE(state["counters"]["commands_sent"].get<int64_t>(), 1);
  auto reply = [&](const std::string& status) {
    const std::lock_guard<std::mutex> lock(inbox.mutex);
    for (const json& m : inbox.messages) {
      if (m.is_object() && m.value("type", "") == "reply" && m.value("status", "") == status) return m;
    }
    return json();
  };
  // The console's timeout is 2 s; 10 s for a loaded machine.
  EXPECT_TRUE(pollUntil(*lcm_, 10.0, [&] { return !reply("no_reply").is_null(); }));
  EXPECT_EQ(reply("no_reply").value("text", ""), "STOP");
  EXPECT_NE(reply("no_reply").value("message", "").find("no reply from controller"), std::string::npos)
      << reply("no_reply").dump();
  EXPECT_EQ(reply("invalid").value("message", ""), "unknown command 'format_disk'") << reply("invalid").dump();
  EXPECT_GE(stops.load(), 2);  // resent while unanswered
  EXPECT_EQ(state["utime"], good.utime);  // the bus and the state unaffected
  lcm_->unsubscribe(sub);

  // The stream: a hello first (robot, URDF address), then states with the fed utime.
  bool streamed = pollUntil(*lcm_, 10.0, [&] {
    const std::lock_guard<std::mutex> lock(inbox.mutex);
    for (const json& m : inbox.messages) {
      if (m.is_object() && m.value("type", "") == "state" && m["utime"] == good.utime) return true;
    }
    return false;
  });
  mg_close_connection(ws);
  EXPECT_TRUE(streamed);
  const std::lock_guard<std::mutex> lock(inbox.mutex);
  ASSERT_FALSE(inbox.messages.empty());
  EXPECT_EQ(inbox.messages.front().value("type", ""), "hello");
  EXPECT_EQ(inbox.messages.front()["robot"]["urdf"], "/robot/lwr4plus.urdf");
  EXPECT_EQ(kitt::test::httpGet(kPort, "/robot/lwr4plus.urdf").status, 200);
  EXPECT_EQ(kitt::test::httpGet(kPort, "/robot/../../etc/passwd").status, 404);
  EXPECT_EQ(kitt::test::httpGet(kPort, "/").status, 200);
}

TEST_F(ConsoleExecutable, BadUrdfAndPortInUseEndItWithOneLine) {
  const std::string exe = kitt::test::binDir() + "/kitt-console";
  const auto help = kitt::harness::runCommand(exe + " --help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* option : {"--lcm-url", "--port", "--bind", "--config", "--urdf"}) {
    EXPECT_NE(help.output.find(option), std::string::npos) << option;
  }
  const auto urdf = kitt::harness::runCommand(exe + " --lcm-url memq:// --urdf /no/such.urdf 2>&1");
  EXPECT_EQ(urdf.exit_code, 1);
  EXPECT_NE(urdf.output.find("/no/such.urdf"), std::string::npos) << urdf.output;
  EXPECT_EQ(std::count(urdf.output.begin(), urdf.output.end(), '\n'), 1) << urdf.output;

  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(kPort + 1);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  ASSERT_EQ(::listen(fd, 1), 0);
  const auto busy = kitt::harness::runCommand(exe + " --lcm-url memq:// --port " +
                                              std::to_string(kPort + 1) + " 2>&1");
  ::close(fd);
  EXPECT_EQ(busy.exit_code, 1);
  EXPECT_NE(busy.output.find("cannot listen on 127.0.0.1:" + std::to_string(kPort + 1)),
            std::string::npos)
      << busy.output;
  EXPECT_EQ(std::count(busy.output.begin(), busy.output.end(), '\n'), 1) << busy.output;
}

}  // namespace
