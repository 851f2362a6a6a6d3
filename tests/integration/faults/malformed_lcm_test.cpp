// Malformed LCM traffic on every channel while a whole teaching loop runs (kitt-sim in
// lockstep, kitt-controller, kitt-learner as processes in a private network namespace; this
// test is the operator and the injector). The bus is lossless (kitt::harness::BusRelay, LCM's
// tcpq over loopback TCP): over udpm each receiver drops a datagram now and then under load, on
// its own, so what a process counted could only be bounded from below by what was sent. Every 5 ms of wall time one message
// goes to the next channel, cycling through the kinds of damage the channel's readers can
// meet: random bytes, a valid fingerprint hash followed by random bytes, a valid message
// cut short, a valid encoding with wrong sizes, and a valid encoding with NaN fields (the last two
// only on the channels a kitt process reads; monitors of the status channels get the
// undecodable kinds). Asserted: the loop completes (fit, corrected execution, refinement,
// execution of the refined version); every process counts exactly what it was sent (the
// controller on TTC_STATUS.rejected_inputs and its exit summary, the sim in its exit summary,
// the learner in LEARNER_STATUS events and rejected/ files); none crashes.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "fault_support.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/harness/bus_relay.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/sim_world_t.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::faults {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

enum Kind { kRandom, kHashRandom, kTruncated, kWrongSize, kNanField, kNumKinds };
const char* kKindNames[kNumKinds] = {"random", "hash+random", "truncated", "wrong sizes", "NaN"};

template <typename Msg>
std::string encode(const Msg& m) {
  std::string b(static_cast<size_t>(m.getEncodedSize()), '\0');
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

template <typename Msg>
std::string hashBytes() {
  const uint64_t h = static_cast<uint64_t>(Msg::getHash());
  std::string b(8, '\0');
  for (int i = 0; i < 8; ++i) b[static_cast<size_t>(i)] = static_cast<char>((h >> (56 - 8 * i)) & 0xff);
  return b;
}

kitt::lwr_status_t status(int n, double value) {
  kitt::lwr_status_t m{};
  m.utime = 1;  // an old time: an answer to it is stale for the sim
  m.num_joints = n;
  const std::vector<double> v(static_cast<size_t>(n), value);
  m.joint_position_measured = m.joint_velocity_estimated = m.joint_position_commanded = v;
  m.joint_position_ipo = m.joint_torque_measured = m.joint_torque_commanded = v;
  m.joint_torque_external = v;
  return m;
}

kitt::lwr_command_t command(int n, double value) {
  kitt::lwr_command_t m{};
  m.utime = 1;
  m.num_joints = n;
  m.joint_position.assign(static_cast<size_t>(n), value);
  m.num_torques = 0;
  return m;
}

// A SET_PARAMS of the controller's parameter fi and the learner's eta, both set to @p value. Each
// injected command has a sequence of its own: a copy with the same sequence would be a resend,
// answered again and not counted again (TEACH_REPLY).
kitt::teach_command_t setParams(int32_t sequence, double value) {
  kitt::teach_command_t m{};
  m.sequence = sequence;
  m.command = kitt::teach_command_t::SET_PARAMS;
  m.num_params = 2;
  m.param_names = {"fi", "eta"};
  m.param_values = {value, value};
  return m;
}

kitt::sim_push_t push(const std::string& link, double force, double duration) {
  kitt::sim_push_t m{};
  m.link = link;
  m.force[1] = force;
  m.duration = duration;
  return m;
}

// One channel: its valid message (to cut short), its wrong-size and NaN variants (empty: none),
// and its fingerprint hash.
struct ChannelSpec {
  const char* channel;
  std::string hash;
  std::function<std::string(int n)> valid;
  std::function<std::string(int n)> wrong_size;
  std::function<std::string(int n)> nan_field;
};

template <typename Msg>
ChannelSpec spec(const char* channel, std::function<std::string(int)> valid,
                 std::function<std::string(int)> wrong = {},
                 std::function<std::string(int)> nan = {}) {
  return {channel, hashBytes<Msg>(), std::move(valid), std::move(wrong), std::move(nan)};
}

class Garbage {
 public:
  Garbage(lcm::LCM& lcm, uint32_t seed) : lcm_(lcm), rng_(seed) {
    const double start[3] = {-0.45, -0.2, 0.05};
    auto demo = [start](int n, int samples, bool nan) {
      kitt::demonstration_t d = batchDemonstration("garbage-" + std::to_string(n), 0, samples, start);
      if (nan) d.position[5][1] = kNan;
      return encode(d);
    };
    auto primitive = [](int n, int dim, bool nan) {
      const double a[3] = {-0.45, -0.2, 0.05};
      const double b[3] = {-0.45, -0.1, 0.05};
      kitt::primitive_t p = linePrimitive("ee", 1000 + n, a, b, 0.2, 0.01);
      if (nan) p.position[3][0] = kNan;
      if (dim != 3) {
        p.dim = dim;
        for (auto& x : p.position) x.resize(static_cast<size_t>(dim));
        for (auto& v : p.velocity) v.resize(static_cast<size_t>(dim));
      }
      return encode(p);
    };
    specs_ = {
        spec<kitt::lwr_status_t>(channels::kLwrStatus, [](int) { return encode(status(7, 0.1)); },
                                 [](int) { return encode(status(6, 0.1)); },
                                 [](int) { return encode(status(7, kNan)); }),
        spec<kitt::lwr_command_t>(channels::kLwrCommand, [](int) { return encode(command(7, 0.1)); },
                                  [](int) { return encode(command(8, 0.1)); },
                                  [](int) { return encode(command(7, kNan)); }),
        spec<kitt::teach_command_t>(channels::kTeachCommand,
                                    [](int n) { return encode(setParams(1'000'000 + n, 5.0)); }, {},
                                    [](int n) { return encode(setParams(1'000'000 + n, kNan)); }),
        spec<kitt::demonstration_t>(channels::kDemonstration, [=](int n) { return demo(n, 50, false); },
                                    [=](int n) { return demo(n, 3, false); },
                                    [=](int n) { return demo(n, 50, true); }),
        spec<kitt::primitive_t>(channels::kPrimitive, [=](int n) { return primitive(n, 3, false); },
                                [=](int n) { return primitive(n, 2, false); },
                                [=](int n) { return primitive(n, 3, true); }),
        spec<kitt::sim_push_t>(channels::kSimPush, [](int) { return encode(push("link_7", 1.0, 0.1)); },
                               [](int) { return encode(push("no_such_link", 1.0, 0.1)); },
                               [](int) { return encode(push("link_7", kNan, 0.1)); }),
        spec<kitt::ttc_status_t>(channels::kTtcStatus, [](int) { return encode(kitt::ttc_status_t{}); }),
        spec<kitt::learner_status_t>(channels::kLearnerStatus,
                                     [](int) { return encode(kitt::learner_status_t{}); }),
        spec<kitt::lwr_fri_state_t>(channels::kLwrFriState,
                                    [](int) { return encode(kitt::lwr_fri_state_t{}); }),
        spec<kitt::sim_world_t>(channels::kSimWorld, [](int) { return encode(kitt::sim_world_t{}); }),
    };
  }

  // Publishes the next message when 5 ms have passed since the previous one.
  void tick() {
    const auto now = Clock::now();
    if (now < next_) return;
    next_ = now + std::chrono::milliseconds(5);
    ChannelSpec& s = specs_[static_cast<size_t>(n_ % static_cast<int>(specs_.size()))];
    const int per_channel = n_ / static_cast<int>(specs_.size());
    std::vector<Kind> kinds = {kRandom, kHashRandom, kTruncated};
    if (s.wrong_size) kinds.push_back(kWrongSize);
    if (s.nan_field) kinds.push_back(kNanField);
    const Kind kind = kinds[static_cast<size_t>(per_channel) % kinds.size()];
    const std::string bytes = make(s, kind, n_);
    ++n_;
    sent_.insert(bytes);
    ++count_[s.channel][kind];
    lcm_.publish(s.channel, bytes.data(), static_cast<unsigned>(bytes.size()));
  }

  bool injected(const void* data, size_t size) const {
    return sent_.count(std::string(static_cast<const char*>(data), size)) != 0;
  }
  int count(const std::string& channel, Kind kind) const {
    const auto it = count_.find(channel);
    if (it == count_.end()) return 0;
    const auto k = it->second.find(kind);
    return k == it->second.end() ? 0 : k->second;
  }
  int undecodable(const std::string& channel) const {
    return count(channel, kRandom) + count(channel, kHashRandom) + count(channel, kTruncated);
  }
  int decodable(const std::string& channel) const {
    return count(channel, kWrongSize) + count(channel, kNanField);
  }
  int total() const { return n_; }
  std::string table() const {
    std::string out;
    for (const auto& s : specs_) {
      out += std::string("  ") + s.channel + ":";
      for (int k = 0; k < kNumKinds; ++k) {
        const int c = count(s.channel, static_cast<Kind>(k));
        if (c > 0) out += std::string(" ") + kKindNames[k] + " " + std::to_string(c);
      }
      out += "\n";
    }
    return out;
  }

 private:
  std::string randomBytes(size_t n) {
    std::string b(n, '\0');
    for (char& c : b) c = static_cast<char>(byte_(rng_));
    return b;
  }

  std::string make(const ChannelSpec& s, Kind kind, int n) {
    switch (kind) {
      case kRandom:
        return randomBytes(1 + static_cast<size_t>(byte_(rng_)));
      case kHashRandom:
        // 0 to 255 random bytes: random array counts and string lengths, which the decoders LCM
        // 1.3.1 generates resized to (or threw on, or read out of bounds for) before the bounds
        // checks of cmake/KittLcmGuard.cmake (tests/integration/faults/README.md).
        return s.hash + randomBytes(static_cast<size_t>(byte_(rng_)));
      case kTruncated: {
        const std::string v = s.valid(n);
        std::uniform_int_distribution<size_t> cut(0, v.size() - 1);
        return v.substr(0, cut(rng_));
      }
      case kWrongSize:
        return s.wrong_size(n);
      case kNanField:
        return s.nan_field(n);
      case kNumKinds:
        break;
    }
    return {};
  }

  lcm::LCM& lcm_;
  std::mt19937 rng_;
  std::uniform_int_distribution<int> byte_{0, 255};
  std::vector<ChannelSpec> specs_;
  Clock::time_point next_{};
  int n_ = 0;
  std::set<std::string> sent_;
  std::map<std::string, std::map<Kind, int>> count_;
};

long long field(const std::string& text, const std::string& pattern) {
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(pattern))) return -1;
  return std::stoll(m[1].str());
}

// @p counted of @p sent malformed messages were counted: exactly (the bus is lossless, every
// message sent arrived; real traffic is never counted as bad).
void expectCounted(long long counted, int sent, const std::string& what) {
  EXPECT_EQ(counted, sent) << what << ": " << counted << " of " << sent << " counted";
}

int countEvents(const BusMonitor& bus, const std::string& text) {
  int n = 0;
  for (const auto& e : bus.learner_events) n += e.find(text) != std::string::npos ? 1 : 0;
  return n;
}

TEST(MalformedLcm, EveryChannelIsCountedAndIgnoredAndTheSessionCompletes) {
  std::string why;
  ASSERT_TRUE(enterPrivateNetwork(&why)) << why;
  const std::string dir = freshTempDir("kitt_faults_malformed");
  const harness::BusRelay relay;
  const std::string url = relay.url();
  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  Garbage garbage(lcm, 2015);
  BusMonitor bus(lcm);
  bus.ignore = [&](const void* data, size_t size) { return garbage.injected(data, size); };

  Child sim, controller, learner;
  sim.start("kitt-sim", {test::binDir() + "/kitt-sim", "--lcm-url", url, "--lockstep",
                         "--config", test::sourcePath("scenarios/robot_task.yaml")},
                        dir + "/sim.log", {.lcm_url = url});
  controller.start("kitt-controller", {test::binDir() + "/kitt-controller", "--lcm-url", url,
                                "--config", test::sourcePath("scenarios/controller_task.yaml")},
                               dir + "/controller.log", {.lcm_url = url});
  learner.start("kitt-learner", {test::binDir() + "/kitt-learner", "--lcm-url", url,
                             "--store", dir + "/store"},
                            dir + "/learner.log", {.lcm_url = url});
  auto logs = [&] {
    return "--- kitt-sim\n" + sim.output() + "--- kitt-controller\n" + controller.output() +
           "--- kitt-learner\n" + learner.output();
  };
  const auto abort = [&] { return !sim.running() || !controller.running() || !learner.running(); };
  // Injection starts once the controller has answered a status (before that it answers no
  // status, not even a bad one) and the learner listens.
  const RoundTrip r = runRoundTrip(lcm, bus, abort, [&] {
    if (bus.ttcs > 0 && bus.learner_statuses > 0) garbage.tick();
  });
  ASSERT_TRUE(r.failed.empty()) << "failed at: " << r.failed << "\n" << bus.summary() << garbage.table() << logs();
  EXPECT_EQ(r.v2.version, 2);
  EXPECT_EQ(r.executed_version, 2);
  std::printf("the loop completed in %.1f s wall with %d malformed messages:\n%s", r.wall_s,
              garbage.total(), garbage.table().c_str());

  // Every counter, once the last injected messages have been handled (polled with a deadline).
  const std::string S = channels::kLwrStatus, C = channels::kLwrCommand,
                    T = channels::kTeachCommand, D = channels::kDemonstration,
                    P = channels::kPrimitive, U = channels::kSimPush;
  const fs::path rejected = fs::path(dir) / "store" / "rejected";
  const int controller_expected = garbage.decodable(S) + garbage.undecodable(S) +
                                  garbage.undecodable(P) + garbage.decodable(P) +
                                  garbage.undecodable(T) + garbage.decodable(T);
  // What the processes report on the bus: the controller's bad statuses, undecodable
  // statuses/primitives/commands, rejected commands and primitives, all on
  // TTC_STATUS.rejected_inputs; the learner keeps each undecodable or invalid DEMONSTRATION in
  // rejected/ with its reason and reports the undecodable ones, the undecodable TEACH_COMMANDs
  // and the NaN eta in LEARNER_STATUS events.
  struct Counted {
    const char* what;
    std::function<long long()> counted;
    int sent;
  };
  const std::vector<Counted> on_bus = {
      {"controller, TTC_STATUS", [&] { return static_cast<long long>(bus.ttc.rejected_inputs); },
       controller_expected},
      {"learner, rejected/*.bin", [&] { return static_cast<long long>(countFiles(rejected, ".bin")); },
       garbage.undecodable(D)},
      {"learner, rejected/*.json", [&] { return static_cast<long long>(countFiles(rejected, ".json")); },
       garbage.decodable(D)},
      {"learner, undecodable TEACH_COMMAND events",
       [&] { return static_cast<long long>(countEvents(bus, "rejected an undecodable TEACH_COMMAND")); },
       garbage.undecodable(T)},
      {"learner, SET_PARAMS events",
       [&] { return static_cast<long long>(countEvents(bus, "SET_PARAMS eta = nan rejected")); },
       garbage.decodable(T)},
      {"learner, undecodable DEMONSTRATION events",
       [&] { return static_cast<long long>(countEvents(bus, "rejected an undecodable DEMONSTRATION")); },
       garbage.undecodable(D)},
  };
  // Lossless: every injected message reaches its readers, so each count reaches what was sent
  // once the readers have handled the last ones (polled with a deadline); then it must be equal.
  waitFor(lcm, [&] {
    if (relay.backlog() != 0) return false;
    for (const Counted& c : on_bus) {
      if (c.counted() < c.sent) return false;
    }
    return true;
  }, 10.0);
  for (const Counted& c : on_bus) expectCounted(c.counted(), c.sent, c.what);
  EXPECT_EQ(bus.undecodable, 0) << "real traffic that this monitor could not decode";

  for (Child* c : {&learner, &controller, &sim}) {
    EXPECT_TRUE(c->stop()) << logs();
    EXPECT_TRUE(c->exitedWith(0)) << logs();
  }
  const std::string cout = controller.output();
  expectCounted(field(cout, "(\\d+) rejected inputs"), garbage.decodable(S),
                "controller, bad statuses");
  expectCounted(field(cout, "(\\d+) undecodable"),
                garbage.undecodable(S) + garbage.undecodable(P) + garbage.undecodable(T),
                "controller, undecodable");
  expectCounted(field(cout, "(\\d+) rejected commands"), garbage.decodable(T),
                "controller, rejected commands");
  // Sim: undecodable commands rejected; decodable ones (and the controller's answers to the
  // bad statuses) carry an old utime: stale. Pushes with NaN or an unknown link: rejected.
  const std::string sout = sim.output();
  expectCounted(field(sout, "commands accepted \\d+, rejected (\\d+)"), garbage.undecodable(C),
                "sim, rejected commands");
  // The controller answers the bad statuses it received, with their old utime.
  expectCounted(field(sout, "stale (\\d+)"), garbage.decodable(C) + garbage.decodable(S),
                "sim, stale commands");
  EXPECT_EQ(field(sout, "lockstep misses (\\d+)"), 0) << sout;
  expectCounted(field(sout, "pushes received \\d+, rejected (\\d+)"),
                garbage.undecodable(U) + garbage.decodable(U), "sim, rejected pushes");
  std::printf("controller: %s", cout.substr(cout.rfind("kitt-controller:")).c_str());
  std::printf("sim: %s", sout.substr(sout.rfind("kitt-sim:")).c_str());
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace kitt::faults
