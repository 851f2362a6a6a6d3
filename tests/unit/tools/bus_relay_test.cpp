// The relay's recording (BusRelay::startRecording): every message it carries, once, in the
// order its clients receive them, stamped with the robot's clock (the utime of the last
// LWR_STATUS), as kitt-logger records a bus; and kitt::bus::open, how processes join it.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include "kitt/bus/bus.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/core/check.hpp"
#include "kitt/harness/bus_relay.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/teach_command_t.hpp"

namespace kitt {
namespace {

namespace fs = std::filesystem;

struct Event {
  int64_t timestamp;
  std::string channel;
  std::vector<uint8_t> data;
};

std::vector<Event> readLog(const std::string& path) {
  std::vector<Event> out;
  lcm::LogFile log(path, "r");
  EXPECT_TRUE(log.good()) << path;
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    const auto* d = static_cast<const uint8_t*>(ev->data);
    out.push_back({ev->timestamp, ev->channel, std::vector<uint8_t>(d, d + ev->datalen)});
  }
  return out;
}

// Waits (deadline, no sleep) until the relay has taken @p n messages on @p channel.
bool relayed(const harness::BusRelay& relay, const std::string& channel, int64_t n) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (relay.published(channel) < n) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::yield();
  }
  return true;
}

kitt::lwr_status_t status(int64_t utime) {
  kitt::lwr_status_t s{};
  s.utime = utime;
  s.num_joints = 7;
  for (auto* v : {&s.joint_position_measured, &s.joint_velocity_estimated,
                  &s.joint_position_commanded, &s.joint_position_ipo, &s.joint_torque_measured,
                  &s.joint_torque_commanded, &s.joint_torque_external}) {
    v->assign(7, 0.1);
  }
  return s;
}

TEST(BusRelay, RecordsEveryMessageOnTheRobotsClock) {
  harness::BusRelay relay;
  lcm::LCM a(relay.url());
  ASSERT_TRUE(a.good());
  const fs::path path = fs::temp_directory_path() / ("kitt_relay_" + std::to_string(::getpid()));
  relay.startRecording(path.string());

  kitt::teach_command_t c{};
  c.sequence = 7;
  c.command = kitt::teach_command_t::STOP;
  a.publish(channels::kTeachCommand, &c);  // before any status: stamped 0
  ASSERT_TRUE(relayed(relay, channels::kTeachCommand, 1));
  const kitt::lwr_status_t s1 = status(1'000);
  a.publish(channels::kLwrStatus, &s1);
  c.sequence = 8;
  a.publish(channels::kTeachCommand, &c);  // after the status of utime 1000
  const kitt::lwr_status_t s2 = status(2'000);
  a.publish(channels::kLwrStatus, &s2);
  ASSERT_TRUE(relayed(relay, channels::kLwrStatus, 2));
  const harness::RecordingCounters n = relay.stopRecording();
  // Published after the recording ended: not in it.
  a.publish(channels::kTeachCommand, &c);
  ASSERT_TRUE(relayed(relay, channels::kTeachCommand, 3));

  EXPECT_EQ(n.events, 4);
  EXPECT_EQ(n.write_errors, 0);
  const std::vector<Event> log = readLog(path.string());
  ASSERT_EQ(log.size(), 4u);
  const std::vector<std::string> channels = {channels::kTeachCommand, channels::kLwrStatus,
                                             channels::kTeachCommand, channels::kLwrStatus};
  const std::vector<int64_t> stamps = {0, 1'000, 1'000, 2'000};
  int64_t bytes = 0;
  for (size_t i = 0; i < log.size(); ++i) {
    EXPECT_EQ(log[i].channel, channels[i]) << i;
    EXPECT_EQ(log[i].timestamp, stamps[i]) << i;
    bytes += static_cast<int64_t>(log[i].data.size());
  }
  EXPECT_EQ(n.bytes, bytes);
  kitt::teach_command_t second{};
  ASSERT_GT(second.decode(log[2].data.data(), 0, static_cast<int>(log[2].data.size())), 0);
  EXPECT_EQ(second.sequence, 8);
  fs::remove(path);
}

TEST(BusRelay, ARecordingToAnUnwritablePathThrowsNamingIt) {
  harness::BusRelay relay;
  try {
    relay.startRecording("/nonexistent-dir/x.lcmlog");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x.lcmlog"), std::string::npos)
        << e.what();
  }
}

int noDelay(int fd) {
  int v = -1;
  socklen_t len = sizeof v;
  if (::getsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &v, &len) != 0) return -1;
  return v;
}

// kitt::bus::open gives a tcpq client TCP_NODELAY (LCM leaves Nagle's algorithm on, which makes
// each message of a lockstep session wait for the hub's ACK); LCM's own client does not have it.
TEST(BusOpen, TcpqClientsSendWithoutNagle) {
  harness::BusRelay relay;
  lcm::LCM plain(relay.url());
  ASSERT_TRUE(plain.good());
  EXPECT_EQ(noDelay(plain.getFileno()), 0);
  const std::unique_ptr<lcm::LCM> opened = bus::open(relay.url(), "kitt-test");
  ASSERT_GE(opened->getFileno(), 0);
  EXPECT_NE(noDelay(opened->getFileno()), 0);
  // Still a working client of the hub.
  kitt::teach_command_t c{};
  c.sequence = 3;
  EXPECT_EQ(opened->publish(channels::kTeachCommand, &c), 0);
  EXPECT_TRUE(relayed(relay, channels::kTeachCommand, 1));
}

TEST(BusOpen, OtherProvidersAreLeftAsLcmOpensThem) {
  const std::unique_ptr<lcm::LCM> memq = bus::open("memq://", "kitt-test");
  EXPECT_FALSE(bus::setNoDelay(*memq, "memq://"));
}

TEST(BusOpen, AnUnusableUrlThrowsNamingTheProcessAndTheUrl) {
  try {
    bus::open("nosuch://x", "kitt-test");
    FAIL() << "no exception";
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "kitt-test: cannot open the LCM bus 'nosuch://x'");
  }
}

}  // namespace
}  // namespace kitt
