// kill -9 of kitt-learner in the middle of an update (a batch re-fit: jobs/ holds the request;
// a refinement: demos/ holds the correction), the real process over udpm in a private network
// namespace. After each crash: no demonstration is lost (demos/ intact, every file parses),
// the restarted learner serves the previous model first (PRIMITIVE republished with the old
// version and the same reference trajectory), then finishes the pending update exactly once.
// The crash points are the learner's own --crash-at hooks (deterministic) and an outside
// SIGKILL as soon as the request is on disk (wherever the worker then is, the outcome must be
// the same). learner_process_test covers the refinement hooks one by one; this test checks
// what a client of the learner sees across the crash.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <filesystem>
#include <memory>
#include <string>

#include "fault_support.hpp"
#include "kitt/harness/bus_relay.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/learner/model_file.hpp"
#include "kitt/learner/demonstration.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::faults {
namespace {

namespace fs = std::filesystem;

constexpr double kStart[3] = {-0.45, -0.20, 0.05};

class LearnerKill : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    ASSERT_TRUE(enterPrivateNetwork(&why)) << why;
    dir_ = freshTempDir("kitt_faults_learner_kill");
    store_ = fs::path(dir_) / "store";
    // A lossless bus: a message sent once is a message received (no resend in these tests).
    relay_ = std::make_unique<harness::BusRelay>();
    lcm_ = std::make_unique<lcm::LCM>(relay_->url());
    ASSERT_TRUE(lcm_->good());
    bus_ = std::make_unique<BusMonitor>(*lcm_);
  }
  void TearDown() override {
    learner_.reset();
    if (!HasFailure()) fs::remove_all(dir_);
  }

  // Starts kitt-learner (optionally with a crash hook) and waits for its first status.
  void start(const std::string& crash_at = "") {
    // What this run of the learner publishes (a previous run is dead: its messages are all
    // in the socket already).
    // Only this test's connection left on the relay and all written to it, then read.
    ASSERT_TRUE(waitFor(*lcm_, [&] { return relay_->settled(1); }, 10.0));
    while (lcm_->handleTimeout(0) > 0) {
    }
    bus_->primitives.clear();
    bus_->learner_events.clear();
    bus_->learner_statuses = 0;
    learner_ = std::make_unique<Child>();
    std::vector<std::string> argv = {test::binDir() + "/kitt-learner", "--store",
                                     store_.string(), "--lcm-url", relay_->url()};
    if (!crash_at.empty()) {
      argv.push_back("--crash-at");
      argv.push_back(crash_at);
    }
    learner_->start("kitt-learner", argv, dir_ + "/learner." + std::to_string(++starts_) + ".log",
                    {.lcm_url = relay_->url()});
    ASSERT_TRUE(wait([&] { return bus_->learner_statuses > 0; }, 30.0))
        << "kitt-learner did not start\n" << learner_->output();
  }

  bool wait(const std::function<bool()>& done, double timeout_s) {
    return waitFor(*lcm_, done, timeout_s, [&] { return !learner_->running(); });
  }

  // Waits for the learner to kill itself at its hook.
  void expectSelfKill() {
    ASSERT_TRUE(waitFor(*lcm_, [&] { return !learner_->running(); }, 30.0))
        << "the crash hook did not fire\n" << learner_->output();
    ASSERT_TRUE(learner_->killedBy(SIGKILL)) << learner_->describeExit();
  }

  void publishBatch(int first, int count) {
    for (int k = first; k < first + count; ++k) {
      const kitt::demonstration_t d =
          batchDemonstration("batch-" + std::to_string(k), k, 600, kStart);
      lcm_->publish(channels::kDemonstration, &d);
    }
    const int expected = static_cast<int>(demos_) + count;
    demos_ = static_cast<size_t>(expected);
    ASSERT_TRUE(wait([&] { return countFiles(store_ / "demos", ".json") == expected; }, 30.0))
        << learner_->output();
  }

  // Every stored demonstration still parses (nothing lost or torn).
  void expectDemonstrationsIntact(int expected) {
    int n = 0;
    for (const auto& e : fs::directory_iterator(store_ / "demos")) {
      if (e.path().extension() != ".json") continue;
      EXPECT_NO_THROW(learner::parseDemonstrationJson(learner::readFile(e.path()), e.path().string()))
          << e.path();
      ++n;
    }
    EXPECT_EQ(n, expected);
    EXPECT_EQ(countFiles(store_ / "rejected", ".json"), 0);
  }

  // After a restart: the first PRIMITIVE of ee is @p old (same version and reference), then
  // version old.version + 1 follows.
  void expectOldThenNew(const kitt::primitive_t& old) {
    ASSERT_TRUE(wait([&] { return bus_->primitiveVersion("ee") > old.version; }, 60.0))
        << "the pending update did not complete\n" << learner_->output();
    ASSERT_GE(bus_->primitives.size(), 2U);
    const kitt::primitive_t& first = bus_->primitives.front();
    EXPECT_EQ(first.version, old.version);
    ASSERT_EQ(first.num_samples, old.num_samples);
    double diff = 0.0;
    for (size_t k = 0; k < first.position.size(); ++k) {
      for (size_t d = 0; d < 3; ++d) {
        diff = std::max(diff, std::fabs(first.position[k][d] - old.position[k][d]));
      }
    }
    EXPECT_EQ(diff, 0.0) << "the republished old version differs";
    EXPECT_EQ(bus_->primitives.back().version, old.version + 1);
    EXPECT_TRUE(bus_->learnerSaid("resuming 1 stored update"));
  }

  const kitt::primitive_t& latest() const { return bus_->primitives.back(); }
  fs::path modelFile(int version) const {
    char name[32];
    std::snprintf(name, sizeof name, "v%06d.json", version);
    return store_ / "models" / "ee" / name;
  }

  // v1 from five batch demonstrations; the learner is then killed.
  kitt::primitive_t fitV1() {
    start();
    publishBatch(0, 5);
    sendCommand(*lcm_, ++sequence_, kitt::teach_command_t::FIT, "ee");
    EXPECT_TRUE(wait([&] { return bus_->primitiveVersion("ee") == 1; }, 60.0))
        << learner_->output();
    const kitt::primitive_t v1 = bus_->primitives.empty() ? kitt::primitive_t{} : latest();
    learner_->kill9();
    return v1;
  }

  // After an outside kill -9 during the update of @p old: restart; the update's version is
  // served at once if it was finished before the signal landed, else @p old is served first and
  // the update completes.
  void restartAfterOutsideKill(const kitt::primitive_t& old, const char* what) {
    const bool finished = fs::exists(modelFile(old.version + 1));
    ASSERT_NO_FATAL_FAILURE(start());
    if (finished) {
      ASSERT_TRUE(wait([&] { return bus_->primitiveVersion("ee") == old.version + 1; }, 30.0));
    } else {
      ASSERT_NO_FATAL_FAILURE(expectOldThenNew(old));
    }
    std::printf("outside kill -9 %s the %s had finished\n", finished ? "after" : "before", what);
  }

  std::string dir_;
  fs::path store_;
  std::unique_ptr<harness::BusRelay> relay_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<BusMonitor> bus_;
  std::unique_ptr<Child> learner_;
  int starts_ = 0;
  size_t demos_ = 0;
  int32_t sequence_ = 0;
};

TEST_F(LearnerKill, DuringABatchFitTheOldModelIsServedAndTheFitCompletes) {
  const kitt::primitive_t v1 = fitV1();
  ASSERT_EQ(v1.version, 1);

  // Two more demonstrations and a re-fit; the learner dies with the new model written to its
  // temporary file, not yet renamed.
  ASSERT_NO_FATAL_FAILURE(start("before-model-rename"));
  ASSERT_TRUE(wait([&] { return bus_->primitiveVersion("ee") == 1; }, 30.0));
  ASSERT_NO_FATAL_FAILURE(publishBatch(5, 2));
  sendCommand(*lcm_, ++sequence_, kitt::teach_command_t::FIT, "ee");
  ASSERT_NO_FATAL_FAILURE(expectSelfKill());
  EXPECT_EQ(countFiles(store_ / "jobs", ".json"), 1);
  EXPECT_FALSE(fs::exists(modelFile(2)));
  EXPECT_EQ(countTemporaries(store_), 1) << "the torn model file";
  expectDemonstrationsIntact(7);

  // Restart: v1 first, then the re-fit from all seven demonstrations.
  ASSERT_NO_FATAL_FAILURE(start());
  ASSERT_NO_FATAL_FAILURE(expectOldThenNew(v1));
  EXPECT_EQ(countFiles(store_ / "jobs", ".json"), 0);
  EXPECT_EQ(countTemporaries(store_), 0);
  const learner::PrimitiveModel m2 = learner::readModelFile(modelFile(2));
  EXPECT_EQ(m2.demonstrations.size(), 7U);
  EXPECT_EQ(m2.origin, "fit");
  const kitt::primitive_t v2 = latest();

  // An outside kill -9 as soon as the next FIT request is on disk.
  ASSERT_NO_FATAL_FAILURE(publishBatch(7, 1));
  sendCommand(*lcm_, ++sequence_, kitt::teach_command_t::FIT, "ee");
  ASSERT_TRUE(wait([&] { return countFiles(store_ / "jobs", ".json") == 1 ||
                                bus_->primitiveVersion("ee") == 3; }, 30.0));
  learner_->kill9();
  expectDemonstrationsIntact(8);
  ASSERT_NO_FATAL_FAILURE(restartAfterOutsideKill(v2, "fit"));
  // Another round trip through the learner, then: exactly three versions, no job left.
  const int64_t statuses = bus_->learner_statuses;
  sendCommand(*lcm_, ++sequence_, kitt::teach_command_t::SET_PARAMS, "", {{"eta", 0.5}});
  ASSERT_TRUE(wait([&] { return bus_->learner_statuses > statuses + 1; }, 30.0));
  EXPECT_EQ(countFiles(store_ / "models" / "ee", ".json"), 3);
  EXPECT_EQ(bus_->primitiveVersion("ee"), 3);
  EXPECT_EQ(countFiles(store_ / "jobs", ".json"), 0);
  EXPECT_EQ(learner::readModelFile(modelFile(3)).demonstrations.size(),
            8U);
  EXPECT_TRUE(learner_->stop());
  EXPECT_TRUE(learner_->exitedWith(0)) << learner_->output();
}

TEST_F(LearnerKill, DuringARefinementTheOldModelIsServedAndTheRefinementCompletes) {
  const kitt::primitive_t v1 = fitV1();
  ASSERT_EQ(v1.version, 1);

  // The correction is stored, then the learner dies before learning from it.
  ASSERT_NO_FATAL_FAILURE(start("after-demo-stored"));
  ASSERT_TRUE(wait([&] { return bus_->primitiveVersion("ee") == 1; }, 30.0));
  const kitt::demonstration_t c1 = refinementOf(v1, "correction-1", 0.04, 1.5);
  lcm_->publish(channels::kDemonstration, &c1);
  ASSERT_NO_FATAL_FAILURE(expectSelfKill());
  expectDemonstrationsIntact(6);

  ASSERT_NO_FATAL_FAILURE(start());
  ASSERT_NO_FATAL_FAILURE(expectOldThenNew(v1));
  const kitt::primitive_t v2 = latest();
  EXPECT_EQ(learner::readModelFile(modelFile(2)).origin, "refine");
  // Before the correction the refined reference is the old one (learner/README.md).
  EXPECT_EQ(v2.position.front(), v1.position.front());

  // An outside kill -9 as soon as the next correction is on disk.
  const kitt::demonstration_t c2 = refinementOf(v2, "correction-2", 0.03, 1.5);
  lcm_->publish(channels::kDemonstration, &c2);
  ASSERT_TRUE(wait([&] { return countFiles(store_ / "demos", ".json") == 7; }, 30.0));
  learner_->kill9();
  expectDemonstrationsIntact(7);
  ASSERT_NO_FATAL_FAILURE(restartAfterOutsideKill(v2, "refinement"));
  const int64_t statuses = bus_->learner_statuses;
  lcm_->publish(channels::kDemonstration, &c2);  // a repeat of a stored id is ignored
  ASSERT_TRUE(wait([&] { return bus_->learnerSaid("id already stored"); }, 30.0));
  ASSERT_TRUE(wait([&] { return bus_->learner_statuses > statuses + 1; }, 30.0));
  EXPECT_EQ(countFiles(store_ / "models" / "ee", ".json"), 3);
  EXPECT_EQ(bus_->primitiveVersion("ee"), 3);
  EXPECT_TRUE(learner_->stop());
  EXPECT_TRUE(learner_->exitedWith(0)) << learner_->output();
}

}  // namespace
}  // namespace kitt::faults
