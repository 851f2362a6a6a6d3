// kitt-log2model end to end on the curated session logs (tests/data/replay/): the models it
// leaves in the store are the session's (the model file, regenerated, gives the logged
// PRIMITIVE bit for bit), --check reports identity and differences through its exit code, and
// bad arguments fail with a message.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <lcm/lcm-cpp.hpp>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "kitt/core/channels.hpp"
#include "kitt/learner/learner_node.hpp"
#include "kitt/learner/model_file.hpp"
#include "kitt/test/paths.hpp"
#include "log_replay.hpp"

namespace kitt::tools {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int code = -1;
  std::string output;
};

Outcome run(const std::string& args) {
  const std::string cmd = test::binDir() + "/kitt-log2model " + args + " 2>&1";
  Outcome r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
  return r;
}

std::string dataLog(const std::string& name) {
  return test::sourcePath("tests/data/replay/" + name);
}

std::vector<kitt::primitive_t> loggedPrimitives(const std::string& path) {
  std::vector<kitt::primitive_t> out;
  lcm::LogFile log(path, "r");
  for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
    if (e->channel != channels::kPrimitive) continue;
    kitt::primitive_t m;
    if (m.decode(e->data, 0, e->datalen) >= 0) out.push_back(m);
  }
  return out;
}

class Log2Model : public ::testing::Test {
 protected:
  void SetUp() override {
    store_ = fs::temp_directory_path() /
             ("kitt_log2model_" + std::to_string(::getpid()) + "_" +
              ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(store_);
  }
  void TearDown() override { fs::remove_all(store_); }
  fs::path store_;
};

TEST_F(Log2Model, TheStoreHoldsTheSessionsModels) {
  const Outcome r = run(dataLog("batch.lcmlog") + " " + dataLog("ee-refine.lcmlog") +
                        " --store " + store_.string() + " --check");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("fit ee from 5 demonstrations -> v1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("check ee v2: identical to the log"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("ee v2 -> " + (store_ / "models" / "ee" / "v000002.json").string()),
            std::string::npos)
      << r.output;

  // The model file itself (not only what was published) regenerates the logged version.
  const learner::PrimitiveModel v2 = learner::readModelFile(store_ / "models" / "ee" /
                                                            "v000002.json");
  EXPECT_EQ(v2.origin, "refine");
  ASSERT_TRUE(v2.reference.has_value());
  const learner::LearnerNodeConfig defaults;
  learner::GenerationRequest request;
  request.method = v2.method;
  request.sample_period = defaults.sample_period;
  const kitt::primitive_t regenerated =
      learner::toPrimitiveMessage(v2, v2.trajectory(request), 0);
  const std::vector<kitt::primitive_t> logged = loggedPrimitives(dataLog("ee-refine.lcmlog"));
  const kitt::primitive_t* logged_v2 = nullptr;
  for (const auto& p : logged) {
    if (p.name == "ee" && p.version == 2) logged_v2 = &p;
  }
  ASSERT_NE(logged_v2, nullptr);
  EXPECT_EQ(comparePrimitives(regenerated, *logged_v2), "");
}

TEST_F(Log2Model, CheckReportsADifferentHistory) {
  // The refinement session alone: no v1 in the store, so the learner fits v1 from the
  // correction; --check must say so and exit 2.
  const Outcome r =
      run(dataLog("ee-refine.lcmlog") + " --store " + store_.string() + " --check");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("difference(s) from the logged PRIMITIVE messages"), std::string::npos)
      << r.output;
  // Without --check the same replay succeeds and leaves its models.
  fs::remove_all(store_);
  const Outcome plain = run(dataLog("ee-refine.lcmlog") + " --store " + store_.string());
  EXPECT_EQ(plain.code, 0) << plain.output;
  EXPECT_TRUE(fs::exists(store_ / "models" / "ee" / "v000001.json"));
}

// A replay on another CPU may differ in the last bits (glibc's exp/log with or without FMA):
// differences up to kReplayRelativeTolerance pass, a real change of the numbers does not.
TEST_F(Log2Model, ComparisonAllowsOnlyLastBitDifferences) {
  const std::vector<kitt::primitive_t> logged = loggedPrimitives(dataLog("batch.lcmlog"));
  ASSERT_FALSE(logged.empty());
  ASSERT_GT(logged[0].num_samples, 10);
  kitt::primitive_t p = logged[0];
  EXPECT_EQ(comparePrimitives(p, logged[0]), "");
  p.position[5][1] *= 1.0 + 1e-13;
  p.transitions[0] *= 1.0 - 1e-12;
  EXPECT_EQ(comparePrimitives(p, logged[0]), "");
  p.position[5][1] = logged[0].position[5][1] + 1e-7;
  const std::string d = comparePrimitives(p, logged[0]);
  EXPECT_NE(d.find("position[5][1]"), std::string::npos) << d;
}

TEST_F(Log2Model, BadArgumentsFail) {
  const Outcome missing = run("/nonexistent.lcmlog --store " + store_.string());
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.output.find("/nonexistent.lcmlog"), std::string::npos) << missing.output;
  const Outcome no_store = run(dataLog("batch.lcmlog"));
  EXPECT_NE(no_store.code, 0);
  EXPECT_NE(no_store.output.find("--store"), std::string::npos) << no_store.output;
  const Outcome method =
      run(dataLog("batch.lcmlog") + " --store " + store_.string() + " --method nope");
  EXPECT_EQ(method.code, 1);
  EXPECT_NE(method.output.find("--method: 'nope' unknown"), std::string::npos) << method.output;
}

}  // namespace
}  // namespace kitt::tools
