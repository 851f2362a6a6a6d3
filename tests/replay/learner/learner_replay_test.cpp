// Replay: curated logs of a real teaching session (tests/data/replay/, cut with kitt-logcut
// from the logs of `./kitt demo`; README there) are read with lcm::LogFile and their
// DEMONSTRATION and TEACH_COMMAND events fed, in log order, to a fresh LearnerNode -- the
// handlers kitt-learner runs live -- over memq://. One node per log on one store, as the
// session runs one kitt-learner per scenario on one store. Every PRIMITIVE the node publishes
// must equal the logged one in every field but utime, bit for bit on the recording machine and
// to 1e-9 relative on another CPU (kReplayRelativeTolerance: glibc's exp/log differ in the last
// bit with and without FMA): the learner is deterministic (no randomness, fixed iteration
// order, one worker), so any larger difference is a change of the learner's numerics (then the
// curated logs are regenerated, README there).
// utime is the learner's clock at publication and is not compared.

#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>

#include <filesystem>
#include <string>

#include "kitt/test/paths.hpp"
#include "log_replay.hpp"

namespace kitt::tools {
namespace {

namespace fs = std::filesystem;

std::string dataLog(const std::string& name) {
  return test::sourcePath("tests/data/replay/" + name);
}

class LearnerReplay : public ::testing::Test {
 protected:
  void SetUp() override {
    store_ = fs::temp_directory_path() /
             ("kitt_learner_replay_" + std::to_string(::getpid()) + "_" +
              ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(store_);
  }
  void TearDown() override { fs::remove_all(store_); }

  learner::LearnerNodeConfig config() const {
    learner::LearnerNodeConfig c;
    c.store = store_;
    return c;
  }

  static void expectSameVersions(const LearnerReplayResult& r) {
    ASSERT_EQ(r.replayed.size(), r.logged.size());
    for (size_t i = 0; i < r.logged.size(); ++i) {
      EXPECT_EQ(comparePrimitives(r.replayed[i], r.logged[i]), "")
          << r.logged[i].name << " v" << r.logged[i].version << " (PRIMITIVE " << i << ")";
    }
  }

  fs::path store_;
};

TEST_F(LearnerReplay, BatchSessionFitsTheLoggedPrimitive) {
  const LearnerReplayResult r = replayIntoLearner(dataLog("batch.lcmlog"), config());
  EXPECT_EQ(r.demonstrations, 5);
  EXPECT_EQ(r.rejected, 0);
  ASSERT_EQ(r.logged.size(), 1u);
  EXPECT_EQ(r.logged[0].name, "ee");
  EXPECT_EQ(r.logged[0].version, 1);
  expectSameVersions(r);
  EXPECT_TRUE(fs::exists(store_ / "models" / "ee" / "v000001.json"));
}

TEST_F(LearnerReplay, RefinementSessionReproducesEveryLoggedVersion) {
  // The batch session first (its own learner), then the refinement session on the same store:
  // the new learner republishes v1 from the store, then refines it with the first corrected
  // execution (v2) and refines v2, a refined version with its spliced reference, with the
  // second (v3).
  const LearnerReplayResult batch = replayIntoLearner(dataLog("batch.lcmlog"), config());
  expectSameVersions(batch);
  const LearnerReplayResult r = replayIntoLearner(dataLog("ee-refine.lcmlog"), config());
  EXPECT_EQ(r.rejected, 0);
  EXPECT_EQ(r.demonstrations, 2);
  ASSERT_EQ(r.logged.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(r.logged[static_cast<size_t>(k)].name, "ee");
    EXPECT_EQ(r.logged[static_cast<size_t>(k)].version, k + 1);
  }
  EXPECT_NE(r.logged[2].generation_method.find("+reference"), std::string::npos);
  expectSameVersions(r);
  auto saw = [&](const std::string& text) {
    for (const auto& e : r.events) {
      if (e.find(text) != std::string::npos) return true;
    }
    return false;
  };
  EXPECT_TRUE(saw("loaded ee v1"));
  EXPECT_TRUE(saw("refined ee v2 with"));
  EXPECT_TRUE(fs::exists(store_ / "models" / "ee" / "v000003.json"));
}

TEST_F(LearnerReplay, ARefinementWithoutItsBaseModelDiffers) {
  // The same refinement session on an empty store: no v1 to refine, so the learner fits v1 from
  // the correction alone. The comparison must see that (the test can fail).
  const LearnerReplayResult r = replayIntoLearner(dataLog("ee-refine.lcmlog"), config());
  ASSERT_FALSE(r.replayed.empty());
  ASSERT_FALSE(r.logged.empty());
  EXPECT_NE(comparePrimitives(r.replayed[0], r.logged[0]), "");
}

}  // namespace
}  // namespace kitt::tools
