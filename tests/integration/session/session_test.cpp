// The teaching session end to end, as `./kitt demo` runs it, checked on the LCM logs the session
// recorded. batch: five kinesthetic demonstrations in teach mode reach the learner, which fits
// 'ee'; the generated trajectory goes from the grasp position to the release position.
// ee-refine: three corrected executions toward p_bar and a refinement after each; the
// autonomous execution then meets the acceptance of the paper's Fig. 3 experiment.
// elbow-refine (Fig. 4): the original motion passes the pole within 1 cm; three pushes teach a
// null-space primitive; the autonomous execution keeps link_3 and link_4 5 cm away.
// thresholds (Fig. 7): the stacks each (fi, fs) allows. impedance (Fig. 6): without contact the
// impedance controller's EE error is hundreds of times TTC's; position control holds its path
// at 20 N. The session is reproducible (session_reproducible_test), so the bounds sit at about
// twice the measured values (or at the paper's limit where that is tighter).

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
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

// One session runs every scenario of ./kitt demo, in its order (the learned primitives flow from
// one to the next).
class Session : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    run_ = fs::temp_directory_path() / ("kitt_session_" + std::to_string(::getpid()));
    fs::remove_all(run_);
    if (::geteuid() != 0) return;
    // The test environment sets LCM_DEFAULT_URL=memq:// for in-process tests; the session's
    // processes need multicast (in their private namespace).
    const std::string cmd = kitt::test::binDir() +
                            "/kitt-session --netns --lcm-url 'udpm://239.255.76.67:7667?ttl=0' "
                            "--run-dir " + run_.string() + " " +
                            kitt::test::sourcePath("scenarios/batch.yaml") + " " +
                            kitt::test::sourcePath("scenarios/ee-refine.yaml") + " " +
                            kitt::test::sourcePath("scenarios/elbow-refine.yaml") + " " +
                            kitt::test::sourcePath("scenarios/thresholds.yaml") + " " +
                            kitt::test::sourcePath("scenarios/impedance.yaml") + " > " +
                            run_.string() + ".out 2>&1";
    rc_ = std::system(cmd.c_str());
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

 public:
  static const fs::path& runDir() { return run_; }
};
fs::path Session::run_;
int Session::rc_ = -1;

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

double dist3(const std::vector<double>& a, const std::vector<double>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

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

  // After three refinements the executed release position is within 5 mm of p_bar (the paper's
  // claim); measured 1.97 mm, bound 4 mm.
  const std::vector<double> p_bar = {-0.5, 0.006, 0.027};
  const std::vector<double>& release = executions[3].samples.back().second;
  const double release_error = dist3(release, p_bar);
  EXPECT_LT(release_error, 0.004);
  // z is not changed by the teaching: p and p_bar share z = 0.027 m (paper Sec. V-B), and the
  // release keeps it. Against the taught release (v1) the change is reported too: the batch
  // hand lands about 1.7 mm below p, so that difference is the simulated teacher's, not kitt's.
  // Measured -1.16 mm (bound: the claim's 2 mm) and 0.52 mm (bound 1 mm).
  const double z_change = release[2] - p_bar[2];
  EXPECT_LT(std::abs(z_change), 0.002);
  const double z_change_taught = release[2] - release_v1_z;
  EXPECT_LT(std::abs(z_change_taught), 0.001);
  // The first 3 s of the motion (before the human took the flange) are unchanged: measured
  // 0.000 mm, because each refined version copies the previous reference before the
  // correction's start (the reference splice, learner/README.md), not by the HMM update.
  double first_change = 0.0;
  for (size_t k = 1; k < 4; ++k) {
    size_t j = 0;
    for (const auto& [ms, p] : executions[k].samples) {
      if (ms >= 3000) break;
      while (j + 1 < executions[0].samples.size() && executions[0].samples[j].first < ms) ++j;
      if (executions[0].samples[j].first != ms) continue;  // a status the logger missed
      first_change = std::max(first_change, dist3(p, executions[0].samples[j].second));
    }
  }
  EXPECT_LT(first_change, 0.001);
  RecordProperty("release_error_m", std::to_string(release_error));
  RecordProperty("z_change_m", std::to_string(z_change));
  RecordProperty("z_change_taught_m", std::to_string(z_change_taught));
  RecordProperty("first_3s_change_m", std::to_string(first_change));
  std::printf("ee-refine: release %.2f mm from p_bar, z %.2f mm from p_bar's (%.2f mm from the "
              "taught release), first 3 s change %.3f mm; push forces %.1f / %.1f / %.1f N, "
              "autonomous %.2f N\n",
              1000.0 * release_error, 1000.0 * z_change, 1000.0 * z_change_taught,
              1000.0 * first_change, executions[0].max_force, executions[1].max_force,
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
// scenario's log (lcm-logger lost ~5 % of them on a loaded machine).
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
  // Measured: 1.9 mm (bound 4 mm); autonomous 76.2 mm (bound: the claim's 5 cm); EE error
  // 0.17 mm (bound 0.35 mm).
  EXPECT_LE(runs[0].min_distance_link34, 0.004) << "the original elbow motion must pass the pole";
  EXPECT_LT(runs[0].max_force, 1.0);
  for (size_t k = 1; k <= 3; ++k) EXPECT_GT(runs[k].max_force, 5.0) << "execution " << k;
  // A null-space primitive taught after the first push and refined after the next two.
  EXPECT_EQ(null_space, 3);
  for (size_t k = 2; k < runs.size(); ++k) EXPECT_TRUE(runs[k].has_ns) << "execution " << k;
  const LoggedRun& last = runs.back();
  EXPECT_TRUE(last.has_ns);
  EXPECT_LT(last.max_force, 1.0);
  EXPECT_GE(last.min_distance_link34, 0.05);
  EXPECT_LE(last.max_ee_error, 0.00035);
  std::printf("elbow-refine: original %.1f mm from the pole, autonomous %.1f mm, EE error %.2f mm; "
              "push forces %.1f / %.1f / %.1f N\n",
              1e3 * runs[0].min_distance_link34, 1e3 * last.min_distance_link34,
              1e3 * last.max_ee_error, runs[1].max_force, runs[2].max_force, runs[3].max_force);
}

TEST_F(Session, ThresholdsSelectTheStacksOfThePaper) {
  int null_space = 0;
  const std::vector<LoggedRun> runs = readLog("thresholds.lcmlog", null_space);
  ASSERT_EQ(runs.size(), 3u);
  // (fi, fs) = (5, 5): [T_ic, T_ee] is the only interaction stack (measured 1,392 steps of it;
  // with fi = fs the stack [T_ee, T_ic] cannot be desired by the rule of Table I, so the zero
  // is a consequence of the thresholds, not a measurement of the controller).
  EXPECT_EQ(runs[0].desired[1], 0);
  EXPECT_GT(runs[0].desired[2], 700);
  // (5, 30): T_ic stays in the null space of T_ee (measured 1,613 steps; the push reaches
  // 18.9 N, and the scripted hand's force limit is 20 N, so fs = 30 N is never crossed).
  EXPECT_GT(runs[1].max_force, 15.0);
  EXPECT_GT(runs[1].desired[1], 800);
  EXPECT_EQ(runs[1].desired[2], 0);
  // The push follows the elbow's free direction (the tasks do not conflict): during the push the
  // flange stays within 3 mm of its reference with T_ic first (measured 2.70 mm) and within 1 mm
  // with T_ic in the null space of T_ee (measured 0.006 mm). Free-motion tracking of the refined
  // primitive is not this claim: under TSan its error reached 1.21 mm before the push, 4.6 s into
  // the execution (0.17 mm in the release build).
  // Measured (5, 5) 2.70 mm (bound: the claim's 3 mm), (5, 30) 0.005 mm during the push (bound
  // 0.01 mm) and 0.17 mm over the execution (bound 0.35 mm).
  EXPECT_LT(runs[0].max_contact_ee_error, 0.003);
  EXPECT_LT(runs[1].max_contact_ee_error, 0.00001);
  EXPECT_LT(runs[1].max_ee_error, 0.00035);
  // (5, 15): both interaction stacks (measured 1,221 and 393 steps), and while T_ic leads the
  // flange leaves its path by 4.19 mm (the paper reports no practical effect of fs when the
  // tasks do not conflict; kitt's push moves the flange: bounded within 2x either way).
  EXPECT_GT(runs[2].desired[1], 600);
  EXPECT_GT(runs[2].desired[2], 190);
  EXPECT_GT(runs[2].max_contact_ee_error, 0.0021);
  EXPECT_LT(runs[2].max_contact_ee_error, 0.0084);
  std::printf("thresholds: desired [Tee,Tic] / [Tic,Tee] steps: (5,5) %d / %d, (5,30) %d / %d, "
              "(5,15) %d / %d; (5,30) max force %.1f N\n",
              runs[0].desired[1], runs[0].desired[2], runs[1].desired[1], runs[1].desired[2],
              runs[2].desired[1], runs[2].desired[2], runs[1].max_force);
  std::printf("thresholds: max EE error during the push (over the execution): "
              "(5,5) %.2f (%.2f) mm, (5,30) %.3f (%.2f) mm, (5,15) %.2f (%.2f) mm\n",
              1e3 * runs[0].max_contact_ee_error, 1e3 * runs[0].max_ee_error,
              1e3 * runs[1].max_contact_ee_error, 1e3 * runs[1].max_ee_error,
              1e3 * runs[2].max_contact_ee_error, 1e3 * runs[2].max_ee_error);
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
  // Measured 911x (the paper's claim is "worse"; the bound is half the measured ratio).
  const double ratio = runs[3].freeRms() / runs[2].freeRms();
  EXPECT_GE(ratio, 450.0);
  // And the impedance controller is stable in the sim (measured max 13.85 mm; with the first
  // rotational damping, 6.3 Nm s/rad on the light wrist, the arm flailed by 1 m).
  EXPECT_LT(runs[3].max_ee_error, 0.028);
  std::printf("impedance: RMS EE error without contact: impedance %.2f mm, TTC %.3f mm (%.1fx); "
              "max EE error: position control %.3f mm, impedance %.2f mm\n",
              1e3 * runs[3].freeRms(), 1e3 * runs[2].freeRms(), ratio, 1e3 * runs[0].max_ee_error,
              1e3 * runs[3].max_ee_error);
}

}  // namespace
