// The teaching session end to end, as `./kitt demo` runs it, checked on the LCM logs the session
// recorded. batch: five kinesthetic demonstrations in teach mode reach the learner, which fits
// 'ee'; the generated trajectory goes from the grasp position to the release position.
// ee-refine: three corrected executions toward p_bar and a refinement after each; the
// autonomous execution then meets the acceptance of the paper's Fig. 3 experiment.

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
#include "kitt/ttc_status_t.hpp"
#include "kitt/test/paths.hpp"

namespace {

namespace fs = std::filesystem;

double distance(const std::vector<double>& a, const double (&b)[3]) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

// One session runs both scenarios (the learned primitive flows from batch to ee-refine).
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
                            kitt::test::sourcePath("scenarios/ee-refine.yaml") + " > " +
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
      if (d.decode(ev->data, 0, ev->datalen) != ev->datalen) {
        ++bad;
        continue;
      }
      EXPECT_EQ(d.primitive, "ee");
      EXPECT_EQ(d.kind, kitt::demonstration_t::KIND_BATCH);
      EXPECT_GT(d.num_samples, 500);  // about 10 s at 10 ms
      ++demonstrations;
    } else if (ev->channel == "PRIMITIVE") {
      kitt::primitive_t p;
      if (p.decode(ev->data, 0, ev->datalen) != ev->datalen) {
        ++bad;
        continue;
      }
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
  // From the grasp position G to the release position p (scenarios/batch.yaml's task), within
  // 2 cm: the human pulls to within 1 cm, and GMR averages the five demonstrations.
  const double kGrasp[3] = {-0.45, -0.20, 0.05};
  const double kRelease[3] = {-0.60, 0.14, 0.027};
  EXPECT_LT(distance(primitive.position.front(), kGrasp), 0.02);
  EXPECT_LT(distance(primitive.position.back(), kRelease), 0.02);
  // Smooth: no step between samples above 2 cm (10 ms; the demonstrations move ~0.1 m/s).
  double max_step = 0.0;
  for (size_t k = 1; k < primitive.position.size(); ++k) {
    const double s[3] = {primitive.position[k - 1][0], primitive.position[k - 1][1],
                         primitive.position[k - 1][2]};
    max_step = std::max(max_step, distance(primitive.position[k], s));
  }
  EXPECT_LT(max_step, 0.02);
  RecordProperty("max_step_m", std::to_string(max_step));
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
      if (m.decode(ev->data, 0, ev->datalen) != ev->datalen) {
        ++bad;
        continue;
      }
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
      if (p.decode(ev->data, 0, ev->datalen) != ev->datalen) {
        ++bad;
        continue;
      }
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

  // After three refinements the executed release position is within 5 mm of p_bar.
  const std::vector<double> p_bar = {-0.5, 0.006, 0.027};
  const std::vector<double>& release = executions[3].samples.back().second;
  const double release_error = dist3(release, p_bar);
  EXPECT_LT(release_error, 0.005);
  // z is not changed by the teaching: p and p_bar share z = 0.027 m (paper Sec. V-B), and the
  // release keeps it. Against the taught release (v1) the change is reported too: the batch
  // hand lands about 1.7 mm below p, so that difference is the simulated teacher's, not kitt's.
  const double z_change = release[2] - p_bar[2];
  EXPECT_LT(std::abs(z_change), 0.002);
  const double z_change_taught = release[2] - release_v1_z;
  EXPECT_LT(std::abs(z_change_taught), 0.005);
  // The first 3 s of the motion (before the human took the flange) are unchanged.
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
              "taught release), first 3 s change %.3f mm\n",
              1000.0 * release_error, 1000.0 * z_change, 1000.0 * z_change_taught,
              1000.0 * first_change);
}

}  // namespace
