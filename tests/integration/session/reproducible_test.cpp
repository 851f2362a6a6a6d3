// Two runs of the same scenarios with the same build give the same session, message for message:
// kitt-session gates the lockstep sim (sim_gate_t), so its commands land at the same simulated
// time however loaded the machine is, and every process takes its time from LWR_STATUS. The two
// runs go at the same time, each in its own network namespace, so each loads the other. Each runs
// on kitt-session's lossless bus (--relay), so the comparison never depends on a datagram
// arriving at the logger.
//
// Compared byte for byte, per channel, in order: LWR_STATUS, LWR_COMMAND, SIM_WORLD,
// TTC_STATUS, DEMONSTRATION, PRIMITIVE. TTC_STATUS is compared with its two wall-clock fields
// (step_time_ns, overruns: measured compute time, ttc_status_t.lcm) set to 0, and LWR_STATUS
// with the copies of the first status that the lockstep sim re-publishes until a controller
// answers (a wall-clock handshake at start-up: how many depends on when the controller
// subscribed) counted once. LEARNER_STATUS and LWR_FRI_STATE carry wall-clock figures and pace
// and are not compared.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "kitt/test/paths.hpp"
#include "kitt/ttc_status_t.hpp"

namespace {

namespace fs = std::filesystem;

using Streams = std::map<std::string, std::vector<std::vector<uint8_t>>>;

const std::vector<std::string> kCompared = {"LWR_STATUS", "LWR_COMMAND",  "SIM_WORLD",
                                            "TTC_STATUS", "DEMONSTRATION", "PRIMITIVE"};

// TTC_STATUS without its wall-clock fields, re-encoded; empty if it does not decode.
std::vector<uint8_t> withoutWallClock(const lcm::LogEvent* ev) {
  kitt::ttc_status_t m;
  if (m.decode(ev->data, 0, ev->datalen) != ev->datalen) return {};
  m.step_time_ns = 0;
  m.overruns = 0;
  std::vector<uint8_t> out(static_cast<size_t>(m.getEncodedSize()));
  m.encode(out.data(), 0, static_cast<int>(out.size()));
  return out;
}

Streams readStreams(const fs::path& log_path) {
  Streams s;
  lcm::LogFile log(log_path.string(), "r");
  EXPECT_TRUE(log.good()) << log_path;
  if (!log.good()) return s;
  for (const lcm::LogEvent* ev = log.readNextEvent(); ev != nullptr; ev = log.readNextEvent()) {
    if (ev->channel == "TTC_STATUS") {
      s[ev->channel].push_back(withoutWallClock(ev));
    } else {
      const auto* b = static_cast<const uint8_t*>(ev->data);
      std::vector<uint8_t> bytes(b, b + ev->datalen);
      auto& stream = s[ev->channel];
      if (ev->channel == "LWR_STATUS" && !stream.empty() && stream.back() == bytes) continue;
      stream.push_back(std::move(bytes));
    }
  }
  return s;
}

int runSession(const fs::path& run) {
  fs::remove_all(run);
  const std::string cmd = kitt::test::binDir() +
                          "/kitt-session --netns --relay "
                          "--run-dir " + run.string() + " " +
                          kitt::test::sourcePath("scenarios/batch.yaml") + " " +
                          kitt::test::sourcePath("scenarios/ee-refine.yaml") + " > " +
                          run.string() + ".out 2>&1";
  return std::system(cmd.c_str());
}

// Index of the first message where the streams differ, or -1 when they are equal.
long firstDifference(const std::vector<std::vector<uint8_t>>& a,
                     const std::vector<std::vector<uint8_t>>& b) {
  const size_t n = std::min(a.size(), b.size());
  for (size_t i = 0; i < n; ++i) {
    if (a[i] != b[i]) return static_cast<long>(i);
  }
  return a.size() == b.size() ? -1 : static_cast<long>(n);
}

TEST(ReproducibleSession, TwoRunsGiveTheSameMessages) {
  ASSERT_EQ(::geteuid(), 0) << "the session needs root for its private network namespaces";
  const fs::path base = fs::temp_directory_path() / ("kitt_repro_" + std::to_string(::getpid()));
  const fs::path run_a = base / "a";
  const fs::path run_b = base / "b";
  fs::create_directories(base);
  int rc_a = -1;
  int rc_b = -1;
  std::thread second([&] { rc_b = runSession(run_b); });
  rc_a = runSession(run_a);
  second.join();
  ASSERT_EQ(rc_a, 0) << "kitt-session failed; its output is in " << run_a.string() << ".out";
  ASSERT_EQ(rc_b, 0) << "kitt-session failed; its output is in " << run_b.string() << ".out";

  bool all_equal = true;
  for (const char* scenario : {"batch", "ee-refine"}) {
    const Streams a = readStreams(run_a / (std::string(scenario) + ".lcmlog"));
    const Streams b = readStreams(run_b / (std::string(scenario) + ".lcmlog"));
    for (const std::string& channel : kCompared) {
      const auto ia = a.find(channel);
      const auto ib = b.find(channel);
      ASSERT_TRUE(ia != a.end() && ib != b.end()) << scenario << ": no " << channel << " logged";
      // Each compared stream is non-trivial: a session that logged nothing would be "equal".
      EXPECT_GT(ia->second.size(), 0U) << scenario << " " << channel;
      const long d = firstDifference(ia->second, ib->second);
      EXPECT_EQ(d, -1) << scenario << " " << channel << ": the runs differ from message #" << d
                       << " on (" << ia->second.size() << " vs " << ib->second.size()
                       << " messages)";
      if (d != -1) all_equal = false;
      RecordProperty(std::string(scenario) + "_" + channel, std::to_string(ia->second.size()));
    }
  }
  if (all_equal && !::testing::Test::HasFailure()) fs::remove_all(base);
}

}  // namespace
