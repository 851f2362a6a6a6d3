// The teaching session end to end, as `./kitt demo` runs it with ideal sensing (its comparison
// run; the realistic one is session_realistic_test's), checked on the LCM logs the session
// recorded. batch: five kinesthetic demonstrations in teach mode reach the learner, which fits
// 'ee'; the generated trajectory goes from the grasp position to the release position.
// ee-refine: three corrected executions toward p_bar and a refinement after each; the
// autonomous execution then meets the acceptance of the paper's Fig. 3 experiment.
// elbow-refine (Fig. 4): the original motion passes the pole within 1 cm; three pushes teach a
// null-space primitive; the autonomous execution keeps link_3 and link_4 5 cm away.
// thresholds (Fig. 7): the stacks each (fi, fs) allows. impedance (Fig. 6): without contact the
// impedance controller's EE error is hundreds of times TTC's; position control holds its path
// at 20 N. The paper's claims are judged by one oracle, tools/report/claims.py, through
// `kitt-report --claims-json` (ThePapersClaimsHold); the other tests check what the scenarios
// do (counts, versions, forces) and kitt's own figures. The session is reproducible
// (TwoRunsGiveTheSameMessages), so the bounds sit at about twice the measured values (or at a
// limit whose reason is given beside it).

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "kitt/demonstration_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/sim_world_t.hpp"
#include "kitt/ttc_status_t.hpp"
#include "kitt/test/paths.hpp"

namespace {

namespace fs = std::filesystem;

double distance(const std::vector<double>& a, const double (&b)[3]) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

// Decodes a logged event into @p m; an event that does not decode exactly is counted in @p bad.
template <class Message>
bool decodeEvent(const lcm::LogEvent* ev, Message& m, int& bad) {
  if (m.decode(ev->data, 0, ev->datalen) == ev->datalen) return true;
  ++bad;
  return false;
}

using Streams = std::map<std::string, std::vector<std::vector<uint8_t>>>;

const std::vector<std::string> kCompared = {"LWR_STATUS", "LWR_COMMAND",   "SIM_WORLD",
                                            "TTC_STATUS", "DEMONSTRATION", "PRIMITIVE",
                                            "GRIPPER_COMMAND"};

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

// The streams of the compared channels of a session log.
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

// Index of the first message where the streams differ, or -1 when they are equal.
long firstDifference(const std::vector<std::vector<uint8_t>>& a,
                     const std::vector<std::vector<uint8_t>>& b) {
  const size_t n = std::min(a.size(), b.size());
  for (size_t i = 0; i < n; ++i) {
    if (a[i] != b[i]) return static_cast<long>(i);
  }
  return a.size() == b.size() ? -1 : static_cast<long>(n);
}

// One session runs every scenario of ./kitt demo, in its order (the learned primitives flow from
// one to the next).
class Session : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    run_ = fs::temp_directory_path() / ("kitt_session_" + std::to_string(::getpid()));
    fs::remove_all(run_);
    if (::geteuid() != 0) return;
    // The session's bus is kitt-session's lossless relay (--relay), in a private namespace: no
    // check below depends on a datagram arriving. Four runs sharing one store, so that the
    // store after batch, after ee-refine and after elbow-refine can be kept for the broken
    // sessions of BrokenSessionsFailTheirClaims. After batch a second session repeats ee-refine
    // in its own directory and namespace (TwoRunsGiveTheSameMessages); each loads the other.
    const std::vector<std::vector<std::string>> parts = {
        {"batch"}, {"ee-refine"}, {"elbow-refine"}, {"thresholds", "impedance"}};
    // The second session repeats ee-refine from a copy of the store after batch, beside the
    // first session's ee-refine and what follows it (repeating batch as well cost the suite a
    // minute: it is the longest scenario).
    rc_repeat_ = -1;
    rc_ = runParts(run_, {parts.front()}, true);
    if (rc_ != 0) return;
    fs::create_directories(run_ / "repeat");
    fs::copy(run_ / "store-batch", run_ / "repeat" / "store", fs::copy_options::recursive);
    std::thread repeat([] { rc_repeat_ = runParts(run_ / "repeat", {{"ee-refine"}}, false); });
    rc_ = runParts(run_, {parts.begin() + 1, parts.end()}, true);
    repeat.join();
  }
  // Runs @p parts one kitt-session each on the store run/store; with @p keep, a copy of the
  // store after each one-scenario part goes to run/store-<scenario>. 0 when every run passed.
  static int runParts(const fs::path& run, const std::vector<std::vector<std::string>>& parts,
                      bool keep) {
    const fs::path store = run / "store";
    for (const auto& part : parts) {
      // Ideal sensing (kitt-sim --sensing ideal): the mechanisms' own numbers; the scenarios'
      // realistic sensing is session_realistic_test's.
      std::string cmd = kitt::test::binDir() + "/kitt-session --netns --relay --sensing ideal "
                        "--run-dir " + run.string() + " --store " + store.string();
      for (const std::string& name : part) {
        cmd += " " + kitt::test::sourcePath("scenarios/" + name + ".yaml");
      }
      cmd += " >> " + run.string() + ".out 2>&1";
      const int rc = std::system(cmd.c_str());
      if (rc != 0) return rc;
      if (keep && part.size() == 1) {
        fs::copy(store, run / ("store-" + part[0]), fs::copy_options::recursive);
      }
    }
    return 0;
  }
  static void TearDownTestSuite() {
    if (rc_ == 0 && !::testing::UnitTest::GetInstance()->failed_test_count()) {
      fs::remove_all(run_);
      fs::remove(run_.string() + ".out");
    }
  }
  void SetUp() override {
    ASSERT_EQ(::geteuid(), 0) << "the session test needs root for its private network namespace";
    ASSERT_EQ(rc_, 0) << "kitt-session failed; its output is in " << run_.string() << ".out";
  }
  static fs::path run_;
  static int rc_;
  static int rc_repeat_;

 public:
  static const fs::path& runDir() { return run_; }
};
fs::path Session::run_;
int Session::rc_ = -1;
int Session::rc_repeat_ = -1;

TEST_F(Session, BatchFitsFiveDemonstrations) {
  const fs::path run = run_;
  lcm::LogFile log((run / "batch.lcmlog").string(), "r");
  ASSERT_TRUE(log.good());
  int demonstrations = 0;
  int bad = 0;
  kitt::primitive_t primitive;
  bool have_primitive = false;
  for (const lcm::LogEvent* ev = log.readNextEvent(); ev != nullptr; ev = log.readNextEvent()) {
    if (ev->channel == "DEMONSTRATION") {
      kitt::demonstration_t d;
      if (!decodeEvent(ev, d, bad)) continue;
      EXPECT_EQ(d.primitive, "ee");
      EXPECT_EQ(d.kind, kitt::demonstration_t::KIND_BATCH);
      EXPECT_GT(d.num_samples, 500);  // about 10 s at 10 ms
      ++demonstrations;
    } else if (ev->channel == "PRIMITIVE") {
      kitt::primitive_t p;
      if (!decodeEvent(ev, p, bad)) continue;
      if (p.name == "ee") {
        primitive = p;
        have_primitive = true;
      }
    }
  }
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(demonstrations, 5);
  ASSERT_TRUE(have_primitive);
  EXPECT_EQ(primitive.version, 1);
  EXPECT_EQ(primitive.num_states, 7);
  ASSERT_GT(primitive.num_samples, 100);
  // From the grasp position G to the release position p (scenarios/batch.yaml's task). Bounds
  // here and below are about twice what the (reproducible) session measures, noted as
  // "measured"; a bound that is a limit of the paper's claim says so. Measured 9.2 mm from G
  // (GMR averages the five demonstrations' starts) and 1.7 mm from p.
  const double kGrasp[3] = {-0.45, -0.20, 0.05};
  const double kRelease[3] = {-0.60, 0.14, 0.027};
  EXPECT_LT(distance(primitive.position.front(), kGrasp), 0.018);
  EXPECT_LT(distance(primitive.position.back(), kRelease), 0.0035);
  // Smooth: no step between samples above 2.7 mm (10 ms; measured 1.34 mm).
  double max_step = 0.0;
  for (size_t k = 1; k < primitive.position.size(); ++k) {
    const double s[3] = {primitive.position[k - 1][0], primitive.position[k - 1][1],
                         primitive.position[k - 1][2]};
    max_step = std::max(max_step, distance(primitive.position[k], s));
  }
  EXPECT_LT(max_step, 0.0027);
  RecordProperty("max_step_m", std::to_string(max_step));
  std::printf("batch: v1 starts %.2f mm from G, ends %.2f mm from p, largest step %.2f mm\n",
              1e3 * distance(primitive.position.front(), kGrasp),
              1e3 * distance(primitive.position.back(), kRelease), 1e3 * max_step);
}

// The executions in a log: maximal runs of EXECUTE statuses with a running primitive, each as
// (execution time rounded to ms -> measured flange position).
struct Execution {
  int version = 0;
  std::vector<std::pair<int64_t, std::vector<double>>> samples;
  double max_force = 0.0;
};

TEST_F(Session, EeRefineReachesTheNewReleasePosition) {
  lcm::LogFile log((run_ / "ee-refine.lcmlog").string(), "r");
  ASSERT_TRUE(log.good());
  std::vector<Execution> executions;
  bool in_run = false;
  double release_v1_z = std::nan("");
  int newest_ee = 0;
  int other_primitives = 0;
  int bad = 0;
  for (const lcm::LogEvent* ev = log.readNextEvent(); ev != nullptr; ev = log.readNextEvent()) {
    if (ev->channel == "TTC_STATUS") {
      kitt::ttc_status_t m;
      if (!decodeEvent(ev, m, bad)) continue;
      const bool running = m.mode == kitt::ttc_status_t::MODE_EXECUTE && m.execution_time > 0.0;
      if (running && !in_run) {
        executions.emplace_back();
        executions.back().version = m.primitive_version;
      }
      in_run = running;
      if (!running) continue;
      Execution& e = executions.back();
      e.samples.emplace_back(std::llround(m.execution_time * 1000.0),
                             std::vector<double>(m.ee_position_measured, m.ee_position_measured + 3));
      e.max_force = std::max(e.max_force, m.force_norm);
    } else if (ev->channel == "PRIMITIVE") {
      kitt::primitive_t p;
      if (!decodeEvent(ev, p, bad)) continue;
      if (p.name != "ee") {
        ++other_primitives;
        continue;
      }
      if (p.version == 1 && !p.position.empty()) release_v1_z = p.position.back()[2];
      newest_ee = std::max(newest_ee, static_cast<int>(p.version));
    }
  }
  EXPECT_EQ(bad, 0);
  // Three corrected executions (versions 1, 2, 3), then the autonomous one with version 4.
  ASSERT_EQ(executions.size(), 4u);
  EXPECT_EQ(newest_ee, 4);
  EXPECT_EQ(other_primitives, 0) << "an end-effector correction taught a null-space primitive";
  for (size_t k = 0; k < 4; ++k) EXPECT_EQ(executions[k].version, static_cast<int>(k) + 1);
  for (size_t k = 0; k < 3; ++k) EXPECT_GT(executions[k].max_force, 15.0) << "execution " << k;
  EXPECT_LT(executions[3].max_force, 1.0);
  ASSERT_TRUE(std::isfinite(release_v1_z));

  // The claims (release at p_bar, first 3 s, z against p_bar's) are ThePapersClaimsHold's.
  // Against the taught release (v1) the release height changes by 0.52 mm (bound 1 mm): the
  // batch hand lands about 1.7 mm below p, so that difference is the simulated teacher's.
  const std::vector<double>& release = executions[3].samples.back().second;
  const double z_change_taught = release[2] - release_v1_z;
  EXPECT_LT(std::abs(z_change_taught), 0.001);
  RecordProperty("z_change_taught_m", std::to_string(z_change_taught));
  std::printf("ee-refine: release z %.2f mm from the taught release; push forces %.1f / %.1f / "
              "%.1f N, autonomous %.2f N\n",
              1000.0 * z_change_taught, executions[0].max_force, executions[1].max_force,
              executions[2].max_force, executions[3].max_force);
}

}  // namespace

namespace {

// One execution of a log (TTC_STATUS in EXECUTE or IMPEDANCE mode while the primitive runs),
// with what the elbow, threshold and impedance checks need.
struct LoggedRun {
  int8_t mode = 0;
  int version = 0;
  bool has_ns = false;
  double max_force = 0.0;
  double max_ee_error = 0.0;
  double max_contact_ee_error = 0.0;  // with contact (‖f_e‖ >= 2 N or a contact link), m
  double max_primitive_error = 0.0;   // against the primitive's own reference, m
  double end_primitive_error = 0.0;   // the same at the run's last status, m
  double max_ee_speed = 0.0;  // measured flange speed between consecutive statuses, m/s
  int64_t prev_utime = -1;
  std::array<double, 3> prev_ee{};
  double free_ss = 0.0;  // sum of squared EE errors without contact (‖f_e‖ < 2 N), m^2
  int free_n = 0;
  int desired[3] = {0, 0, 0};
  int64_t first_utime = 0;
  int64_t last_utime = 0;
  double min_distance_link34 = 1e9;  // SIM_WORLD, link_3 and link_4 to any obstacle, m
  double freeRms() const { return free_n ? std::sqrt(free_ss / free_n) : std::nan(""); }
};

// LWR_STATUS messages missing from a log: the sim publishes one every 1 ms of simulated time
// (utime, bytes 8-15 after the fingerprint), so a jump of more than 1000 µs is a lost message.
int64_t lostStatuses(const fs::path& path, int64_t& statuses) {
  lcm::LogFile log(path.string(), "r");
  int64_t lost = 0;
  int64_t prev = -1;
  statuses = 0;
  if (!log.good()) return -1;
  for (const lcm::LogEvent* ev = log.readNextEvent(); ev != nullptr; ev = log.readNextEvent()) {
    if (ev->channel != "LWR_STATUS" || ev->datalen < 16) continue;
    const auto* b = static_cast<const uint8_t*>(ev->data);
    uint64_t u = 0;
    for (int i = 8; i < 16; ++i) u = (u << 8) | b[i];
    const auto utime = static_cast<int64_t>(u);
    if (prev >= 0 && utime > prev + 1000) lost += (utime - prev) / 1000 - 1;
    prev = std::max(prev, utime);
    ++statuses;
  }
  return lost;
}

// null_space_version: the newest version of a primitive other than "ee" in the log.
std::vector<LoggedRun> readRuns(const fs::path& path, int& bad, int& null_space_version) {
  std::vector<LoggedRun> runs;
  lcm::LogFile log(path.string(), "r");
  if (!log.good()) return runs;
  bool in_run = false;
  std::vector<kitt::sim_world_t> world;
  for (const lcm::LogEvent* ev = log.readNextEvent(); ev != nullptr; ev = log.readNextEvent()) {
    if (ev->channel == "TTC_STATUS") {
      kitt::ttc_status_t m;
      if (!decodeEvent(ev, m, bad)) continue;
      const bool running = (m.mode == kitt::ttc_status_t::MODE_EXECUTE ||
                            m.mode == kitt::ttc_status_t::MODE_IMPEDANCE) &&
                           m.execution_time > 0.0;
      if (running && !in_run) {
        runs.emplace_back();
        runs.back().mode = m.mode;
        runs.back().version = m.primitive_version;
        runs.back().first_utime = m.utime;
      }
      in_run = running;
      if (!running) continue;
      LoggedRun& r = runs.back();
      r.last_utime = m.utime;
      r.has_ns = r.has_ns || !m.ns_link.empty();
      r.max_force = std::max(r.max_force, m.force_norm);
      r.max_ee_error = std::max(r.max_ee_error, m.ee_position_error);
      r.max_primitive_error = std::max(r.max_primitive_error, m.ee_primitive_error);
      r.end_primitive_error = m.ee_primitive_error;
      if (r.prev_utime >= 0 && m.utime > r.prev_utime) {
        const double dx = m.ee_position_measured[0] - r.prev_ee[0];
        const double dy = m.ee_position_measured[1] - r.prev_ee[1];
        const double dz = m.ee_position_measured[2] - r.prev_ee[2];
        const double dt = 1e-6 * static_cast<double>(m.utime - r.prev_utime);
        r.max_ee_speed = std::max(r.max_ee_speed, std::sqrt(dx * dx + dy * dy + dz * dz) / dt);
      }
      r.prev_utime = m.utime;
      for (int i = 0; i < 3; ++i) r.prev_ee[static_cast<size_t>(i)] = m.ee_position_measured[i];
      if (m.force_norm < 2.0 && m.contact_link.empty()) {
        r.free_ss += m.ee_position_error * m.ee_position_error;
        ++r.free_n;
      } else {
        r.max_contact_ee_error = std::max(r.max_contact_ee_error, m.ee_position_error);
      }
      if (m.desired_stack >= 0 && m.desired_stack < 3) ++r.desired[m.desired_stack];
    } else if (ev->channel == "SIM_WORLD") {
      kitt::sim_world_t w;
      if (!decodeEvent(ev, w, bad)) continue;
      world.push_back(w);
    } else if (ev->channel == "PRIMITIVE") {
      kitt::primitive_t p;
      if (!decodeEvent(ev, p, bad)) continue;
      if (p.name != "ee") null_space_version = std::max(null_space_version, p.version);
    }
  }
  // SIM_WORLD's utime is the simulated time, the clock of TTC_STATUS.utime.
  for (const kitt::sim_world_t& w : world) {
    for (LoggedRun& r : runs) {
      if (w.utime < r.first_utime || w.utime > r.last_utime) continue;
      for (int l = 0; l < w.num_links; ++l) {
        const std::string& name = w.link_names[static_cast<size_t>(l)];
        if (name != "link_3" && name != "link_4") continue;
        for (int o = 0; o < w.num_obstacles; ++o) {
          const size_t k = static_cast<size_t>(l * w.num_obstacles + o);
          if (k < w.link_obstacle_distance.size()) {
            r.min_distance_link34 = std::min(r.min_distance_link34, w.link_obstacle_distance[k]);
          }
        }
      }
    }
  }
  return runs;
}

// The runs of one of the session's logs; every message in it decodes.
std::vector<LoggedRun> readLog(const std::string& name, int& null_space_version) {
  int bad = 0;
  std::vector<LoggedRun> runs = readRuns(Session::runDir() / name, bad, null_space_version);
  EXPECT_EQ(bad, 0) << name;
  return runs;
}

// The logs hold every message: not one LWR_STATUS of the 1 kHz stream is missing from any
// scenario's log. Over the lossless bus every status reaches kitt-logger, so a gap is the
// logger's (lcm-logger's 30-message queue lost ~5 % of them on a loaded machine).
// Two runs of the same scenarios with the same build give the same session, message for message:
// kitt-session gates the lockstep sim (sim_gate_t), so its commands land at the same simulated
// time however loaded the machine is, and every process takes its time from LWR_STATUS. The
// second run (run_/repeat: ee-refine, from a copy of the store after batch: refinements, the
// grasp taught on a cue, the gripper) goes at the same time as the first, each in its own
// network namespace, so each loads the other; each runs on kitt-session's lossless bus, so the
// comparison never depends on a datagram arriving. (Batch's fit is the learner replay test's:
// bit for bit from the logged demonstrations.)
//
// Compared byte for byte, per channel, in order: LWR_STATUS, LWR_COMMAND, SIM_WORLD,
// TTC_STATUS, DEMONSTRATION, PRIMITIVE, GRIPPER_COMMAND. TTC_STATUS is compared with its two wall-clock fields
// (step_time_ns, overruns: measured compute time, ttc_status_t.lcm) set to 0, and LWR_STATUS
// with the copies of the first status that the lockstep sim re-publishes until a controller
// answers (a wall-clock handshake at start-up: how many depends on when the controller
// subscribed) counted once. LEARNER_STATUS and LWR_FRI_STATE carry wall-clock figures and pace,
// and the log's timestamps (the relay's robot clock when a message passed) depend on when it
// was sent; none of them is compared.
TEST_F(Session, TwoRunsGiveTheSameMessages) {
  ASSERT_EQ(rc_repeat_, 0) << "the second kitt-session failed; its output is in "
                           << (run_ / "repeat").string() << ".out";
  for (const char* scenario : {"ee-refine"}) {
    const Streams a = readStreams(run_ / (std::string(scenario) + ".lcmlog"));
    const Streams b = readStreams(run_ / "repeat" / (std::string(scenario) + ".lcmlog"));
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
      RecordProperty(std::string(scenario) + "_" + channel, std::to_string(ia->second.size()));
    }
  }
}

TEST_F(Session, EveryLogIsComplete) {
  for (const char* name : {"batch.lcmlog", "ee-refine.lcmlog", "elbow-refine.lcmlog",
                           "thresholds.lcmlog", "impedance.lcmlog"}) {
    int64_t statuses = 0;
    EXPECT_EQ(lostStatuses(Session::runDir() / name, statuses), 0) << name;
    EXPECT_GT(statuses, 40000) << name;
  }
}

TEST_F(Session, ElbowRefineTeachesTheElbowToAvoidThePole) {
  int null_space = 0;
  const std::vector<LoggedRun> runs = readLog("elbow-refine.lcmlog", null_space);
  // The original motion, three corrected executions, the autonomous one.
  ASSERT_EQ(runs.size(), 5u);
  EXPECT_FALSE(runs[0].has_ns);
  // Measured: 1.9 mm (bound 4 mm). The autonomous execution's clearance and EE error are the
  // elbow claim's (ThePapersClaimsHold).
  EXPECT_LE(runs[0].min_distance_link34, 0.004) << "the original elbow motion must pass the pole";
  EXPECT_LT(runs[0].max_force, 1.0);
  for (size_t k = 1; k <= 3; ++k) EXPECT_GT(runs[k].max_force, 5.0) << "execution " << k;
  // A null-space primitive taught after the first push and refined after the next two.
  EXPECT_EQ(null_space, 3);
  for (size_t k = 2; k < runs.size(); ++k) EXPECT_TRUE(runs[k].has_ns) << "execution " << k;
  const LoggedRun& last = runs.back();
  EXPECT_TRUE(last.has_ns);
  EXPECT_LT(last.max_force, 1.0);
  std::printf("elbow-refine: original %.1f mm from the pole, autonomous %.1f mm, EE error %.2f mm; "
              "push forces %.1f / %.1f / %.1f N\n",
              1e3 * runs[0].min_distance_link34, 1e3 * last.min_distance_link34,
              1e3 * last.max_ee_error, runs[1].max_force, runs[2].max_force, runs[3].max_force);
}

TEST_F(Session, ThresholdsSelectTheStacksOfThePaper) {
  int null_space = 0;
  const std::vector<LoggedRun> runs = readLog("thresholds.lcmlog", null_space);
  ASSERT_EQ(runs.size(), 3u);
  // (5, 5) and (5, 30) are the claims fifs5, fifs5err and fs30 (ThePapersClaimsHold). Here:
  // the (5, 30) push is strong enough to matter (measured 18.9 N, above fi; the scripted hand's
  // force limit is 20 N, below fs) and its free motion is tracked (measured 0.17 mm over the
  // execution, bound 0.35 mm; under TSan 1.21 mm, 4.6 s in, before the push).
  EXPECT_GT(runs[1].max_force, 15.0);
  EXPECT_LT(runs[1].max_ee_error, 0.00035);
  // (5, 15): both interaction stacks (measured 1,222 and 393 steps), and while T_ic leads the
  // flange leaves its path (measured 8.88 mm; the paper reports no practical effect of fs when
  // the tasks do not conflict; kitt's push conflicts, see the fifs5err claim: bounded within 2x
  // either way).
  EXPECT_GT(runs[2].desired[1], 600);
  EXPECT_GT(runs[2].desired[2], 190);
  EXPECT_GT(runs[2].max_contact_ee_error, 0.0044);
  EXPECT_LT(runs[2].max_contact_ee_error, 0.018);
  // (5, 5): the elbow push moves the flange off the primitive while T_ic leads (the fifs5err
  // claim, not reproduced: measured 52.2 mm, bounded within 2x either way), and the flange goes
  // back to the primitive when the push ends: the end-effector reference follows only a hand on
  // the end effector (measured 0.17 mm at the end, the free-motion tracking error; it stayed
  // 56.6 mm off when the reference followed every contact).
  EXPECT_GT(runs[0].max_primitive_error, 0.026);
  EXPECT_LT(runs[0].max_primitive_error, 0.105);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_LT(runs[k].end_primitive_error, 0.00035) << "thresholds execution " << k + 1;
  }
  // The way back is no snap: the flange's peak speed in (5, 5) (measured 0.19 m/s, after the
  // push) stays within twice that of the primitive's own motion ((5, 30), T_ic in the null space
  // of T_ee: measured 0.13 m/s).
  EXPECT_LT(runs[0].max_ee_speed, 2.0 * runs[1].max_ee_speed);
  EXPECT_LT(runs[1].max_ee_speed, 0.27);
  std::printf("thresholds: desired [Tee,Tic] / [Tic,Tee] steps: (5,5) %d / %d, (5,30) %d / %d, "
              "(5,15) %d / %d; (5,30) max force %.1f N\n",
              runs[0].desired[1], runs[0].desired[2], runs[1].desired[1], runs[1].desired[2],
              runs[2].desired[1], runs[2].desired[2], runs[1].max_force);
  std::printf("thresholds: max EE error during the push (over the execution): "
              "(5,5) %.2f (%.2f) mm, (5,30) %.3f (%.2f) mm, (5,15) %.2f (%.2f) mm\n",
              1e3 * runs[0].max_contact_ee_error, 1e3 * runs[0].max_ee_error,
              1e3 * runs[1].max_contact_ee_error, 1e3 * runs[1].max_ee_error,
              1e3 * runs[2].max_contact_ee_error, 1e3 * runs[2].max_ee_error);
  std::printf("thresholds: peak flange speed (5,5) %.3f m/s, (5,30) %.3f m/s, (5,15) %.3f m/s\n",
              runs[0].max_ee_speed, runs[1].max_ee_speed, runs[2].max_ee_speed);
  std::printf("thresholds: against the primitive, max / at the end: (5,5) %.2f / %.2f mm, "
              "(5,30) %.2f / %.2f mm, (5,15) %.2f / %.2f mm\n",
              1e3 * runs[0].max_primitive_error, 1e3 * runs[0].end_primitive_error,
              1e3 * runs[1].max_primitive_error, 1e3 * runs[1].end_primitive_error,
              1e3 * runs[2].max_primitive_error, 1e3 * runs[2].end_primitive_error);
}

TEST_F(Session, ImpedanceTracksWorseThanTtcWithoutContact) {
  int null_space = 0;
  const std::vector<LoggedRun> runs = readLog("impedance.lcmlog", null_space);
  // position (contact), impedance (contact), TTC, impedance, TTC (contact).
  ASSERT_EQ(runs.size(), 5u);
  const int8_t kImp = kitt::ttc_status_t::MODE_IMPEDANCE;
  const int8_t kExe = kitt::ttc_status_t::MODE_EXECUTE;
  EXPECT_EQ(runs[0].mode, kExe);
  EXPECT_EQ(runs[1].mode, kImp);
  EXPECT_EQ(runs[2].mode, kExe);
  EXPECT_EQ(runs[3].mode, kImp);
  EXPECT_EQ(runs[4].mode, kExe);
  for (size_t k : {0u, 1u, 4u}) EXPECT_GT(runs[k].max_force, 5.0) << "execution " << k;
  EXPECT_LT(runs[2].max_force, 2.0);
  // Position control (fi = 100 N) keeps its path under the 20 N pull (measured 0.171 mm).
  EXPECT_LT(runs[0].max_ee_error, 0.00035);
  ASSERT_GT(runs[2].free_n, 5000);
  ASSERT_GT(runs[3].free_n, 5000);
  // The ratio of the two is the impedance claim's (ThePapersClaimsHold; measured 911x).
  const double ratio = runs[3].freeRms() / runs[2].freeRms();
  // And the impedance controller is stable in the sim (measured max 13.85 mm; with the first
  // rotational damping, 6.3 Nm s/rad on the light wrist, the arm flailed by 1 m).
  EXPECT_LT(runs[3].max_ee_error, 0.028);
  std::printf("impedance: RMS EE error without contact: impedance %.2f mm, TTC %.3f mm (%.1fx); "
              "max EE error: position control %.3f mm, impedance %.2f mm\n",
              1e3 * runs[3].freeRms(), 1e3 * runs[2].freeRms(), ratio, 1e3 * runs[0].max_ee_error,
              1e3 * runs[3].max_ee_error);
}

// The paper's claims, judged by the one oracle (tools/report/claims.py) on this session's logs:
// every claim has a verdict, and every verdict is PASS but fifs5err's, which kitt does not
// reproduce (FAIL; its measured value is checked in ThresholdsSelectTheStacksOfThePaper, the
// reason is in claims.py), and z's (below). claims_broken_test shows each check failing on a deliberately broken
// session.
TEST_F(Session, ThePapersClaimsHold) {
  const fs::path json = run_ / "claims.json";
  std::string cmd = kitt::test::binDir() + "/kitt-report --no-figures --out " +
                    (run_ / "report").string() + " --claims-json " + json.string();
  for (const char* name : {"batch", "ee-refine", "elbow-refine", "thresholds", "impedance"}) {
    cmd += " " + (run_ / (std::string(name) + ".lcmlog")).string();
  }
  cmd += " > " + (run_ / "report.out").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "kitt-report failed: " << (run_ / "report.out");
  std::ifstream in(json);
  const nlohmann::json rows = nlohmann::json::parse(in);
  std::map<std::string, int> judged;
  for (const auto& row : rows) {
    const std::string key = row.at("key");
    const std::string result = row.at("result");
    if (result == "n.a.") continue;
    ++judged[key];
    // z: the grasp taught by touch in ee-refine (a tap that leaves the flange up to 3 mm from
    // where it lay) moves the learned end 0.9 mm lower than without touch targets: -2.0 mm
    // against the 2 mm limit (measured -1.1 mm without; README.md's claims table).
    const char* expected = key == "fifs5err" || key == "z" ? "FAIL" : "PASS";
    EXPECT_EQ(result, expected) << key << " (" << row.at("log").get<std::string>()
                              << "): " << row.at("measured").get<std::string>() << " against "
                              << row.at("limit").get<std::string>();
    std::printf("claim %-9s %s %s: %s\n", key.c_str(), result.c_str(),
                row.at("log").get<std::string>().c_str(),
                row.at("measured").get<std::string>().c_str());
  }
  for (const char* key : {"batch", "reach", "first3", "z", "elbow", "fs30", "fifs5", "fifs5err",
                          "place", "smooth", "impedance"}) {
    EXPECT_GE(judged[key], 1) << "no verdict for claim " << key;
  }
}

// Each claim check fails on a session broken on purpose (one change each: 5 states, eta = 0, no
// reference splice, a hand above p_bar, no elbow correction, fi = fs, a hard switch, a weak EE
// task, stiff impedance gains): tests/integration/session/claims_broken_test.py, from this
// session's stores.
TEST_F(Session, BrokenSessionsFailTheirClaims) {
  const std::string bin = kitt::test::binDir();
  const std::string cmd =
      "KITT_BIN=" + bin + " KITT_SOURCE=" + kitt::test::sourcePath("") +
      " KITT_PYTHON_TYPES=" + kitt::test::binaryDir() + "/lcmtypes/python KITT_REPORT_DIR=" +
      kitt::test::sourcePath("tools/report") + " KITT_CLAIMS_STORES=" +
      (run_ / "store-batch").string() + ":" + (run_ / "store-ee-refine").string() + ":" +
      (run_ / "store-elbow-refine").string() + " /usr/bin/python3 " +
      kitt::test::sourcePath("tests/integration/session/claims_broken_test.py") + " > " +
      (run_ / "broken.out").string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(run_ / "broken.out");
  const std::string out((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::printf("%s", out.c_str());
  EXPECT_EQ(rc, 0) << "the broken sessions: " << (run_ / "broken.out");
}

}  // namespace
