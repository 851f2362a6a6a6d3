// The real kitt-learner process inside a private network namespace, on a lossless bus
// (kitt::harness::BusRelay: every message is sent once): kill -9 at every stage of an update
// loses nothing, the restart finishes the update from the store, and nothing is learned twice. Waits are on observable messages, files and process exits, each
// with a deadline.

#include <gtest/gtest.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "kitt/core/channels.hpp"
#include "kitt/harness/bus_relay.hpp"
#include "kitt/harness/child.hpp"
#include "kitt/harness/netns.hpp"
#include "kitt/learner/learner_node.hpp"
#include "kitt/learner/refinement.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::learner {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;


struct Collector {
  std::vector<kitt::primitive_t> primitives;
  int statuses = 0;
  void onPrimitive(const lcm::ReceiveBuffer*, const std::string&, const kitt::primitive_t* m) {
    primitives.push_back(*m);
  }
  void onStatus(const lcm::ReceiveBuffer*, const std::string&, const kitt::learner_status_t*) {
    ++statuses;
  }
  bool has(int version) const {
    for (const auto& p : primitives) {
      if (p.version == version) return true;
    }
    return false;
  }
};

std::vector<std::string> learnerArgv(const fs::path& store, const std::string& url,
                                     const std::string& crash_at) {
  std::vector<std::string> args = {test::binDir() + "/kitt-learner", "--store", store.string(),
                                   "--url", url};
  if (!crash_at.empty()) {
    args.push_back("--crash-at");
    args.push_back(crash_at);
  }
  return args;
}

kitt::demonstration_t message(const Matrix& x, const std::string& id, int8_t kind,
                              int base_version, double correction_start) {
  kitt::demonstration_t m;
  m.utime = 1;
  m.id = id;
  m.primitive = "ee";
  m.kind = kind;
  m.base_version = base_version;
  m.source = "process_test";
  m.point_in_link[0] = m.point_in_link[1] = m.point_in_link[2] = 0.0;
  m.correction_start = correction_start;
  m.sample_period = 0.01;
  m.num_samples = static_cast<int32_t>(x.cols());
  m.num_dims = 3;
  m.dim_names = {"x", "y", "z"};
  for (Eigen::Index k = 0; k < x.cols(); ++k) {
    m.t.push_back(0.01 * static_cast<double>(k));
    m.position.push_back({x(0, k), x(1, k), x(2, k)});
  }
  return m;
}

class Process : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    ASSERT_TRUE(harness::enterPrivateNetwork(&why)) << why;
    store_ = fs::temp_directory_path() / ("kitt_learner_process_" + std::to_string(::getpid()));
    fs::remove_all(store_);
    relay_ = std::make_unique<harness::BusRelay>();
    lcm_ = std::make_unique<lcm::LCM>(relay_->url());
    ASSERT_TRUE(lcm_->good());
    lcm_->subscribe(channels::kPrimitive, &Collector::onPrimitive, &seen_);
    lcm_->subscribe(channels::kLearnerStatus, &Collector::onStatus, &seen_);
  }
  void TearDown() override {
    learner_.kill9();
    fs::remove_all(store_);
    fs::remove(log_);
  }

  // Handles LCM traffic until done() or the deadline.
  bool waitFor(const std::function<bool()>& done, int seconds = 60) {
    const auto deadline = Clock::now() + std::chrono::seconds(seconds);
    while (Clock::now() < deadline) {
      if (done()) return true;
      lcm_->handleTimeout(5);
    }
    return done();
  }

  void start(const std::string& crash_at = "") {
    // What a previous run published is with this test's LCM once only its connection is left
    // on the relay and all was written to it; read it before counting afresh.
    ASSERT_TRUE(waitFor([&] { return relay_->settled(1); }, 10));
    while (lcm_->handleTimeout(0) > 0) {
    }
    seen_ = Collector{};
    learner_.start("kitt-learner", learnerArgv(store_, relay_->url(), crash_at), log_.string(),
                   {.lcm_url = {}, .netns_fd = -1, .append_log = true});
    // Ready when its first LEARNER_STATUS arrives.
    ASSERT_TRUE(waitFor([&] { return seen_.statuses > 0; })) << "kitt-learner did not start";
  }

  // Waits for the learner's exit.
  void waitExit() { EXPECT_TRUE(waitFor([&] { return !learner_.running(); })); }

  void killNow() { learner_.kill9(); }

  int files(const fs::path& dir, const std::string& ext) const {
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir)) n += e.path().extension() == ext ? 1 : 0;
    return n;
  }

  kitt::demonstration_t correction(const kitt::primitive_t& p, const std::string& id, double dy) {
    Matrix x(3, p.num_samples);
    for (int k = 0; k < p.num_samples; ++k) {
      const double u = std::clamp((k * 0.01 - 3.0) / 2.0, 0.0, 1.0);
      for (int d = 0; d < 3; ++d) x(d, k) = p.position[static_cast<size_t>(k)][static_cast<size_t>(d)];
      x(1, k) += dy * u * u * (3.0 - 2.0 * u);
    }
    return message(x, id, kitt::demonstration_t::KIND_REFINEMENT, p.version, 3.0);
  }

  const kitt::primitive_t& latest() const { return seen_.primitives.back(); }

  fs::path store_;
  fs::path log_ = fs::temp_directory_path() /
                 ("kitt_learner_process_" + std::to_string(::getpid()) + ".log");
  std::unique_ptr<harness::BusRelay> relay_;
  std::unique_ptr<lcm::LCM> lcm_;
  Collector seen_;
  harness::Child learner_;
};

TEST_F(Process, KillNineDuringUpdatesLosesNothing) {
  // 1. Batch fit.
  start();
  for (int k = 0; k < 5; ++k) {
    Matrix x(3, 1000);
    for (int j = 0; j < 1000; ++j) {
      const double u = j / 999.0, s = u * u * (3.0 - 2.0 * u);
      x.col(j) = Eigen::Vector3d(-0.55 - 0.05 * s + 0.002 * k, -0.15 + 0.29 * s,
                                 0.2 - 0.17 * s + 0.1 * std::sin(3.14159 * s));
    }
    const auto m = message(x, "batch-" + std::to_string(k), kitt::demonstration_t::KIND_BATCH, 0, -1.0);
    lcm_->publish(channels::kDemonstration, &m);
  }
  kitt::teach_command_t fit;
  fit.utime = 1;
  fit.sequence = 1;
  fit.command = kitt::teach_command_t::FIT;
  fit.primitive = "ee";
  fit.num_params = 0;
  lcm_->publish(channels::kTeachCommand, &fit);
  ASSERT_TRUE(waitFor([&] { return seen_.has(1); }));
  const kitt::primitive_t v1 = latest();
  killNow();

  // 2. Crash between writing the new model's temporary file and renaming it.
  start("before-model-rename");
  ASSERT_TRUE(waitFor([&] { return seen_.has(1); }));  // republished on start
  const auto c1 = correction(v1, "corr-1", 0.05);
  lcm_->publish(channels::kDemonstration, &c1);
  waitExit();
  ASSERT_TRUE(learner_.killedBy(SIGKILL)) << learner_.describeExit();
  EXPECT_EQ(files(store_ / "demos", ".json"), 6);
  EXPECT_FALSE(fs::exists(store_ / "models" / "ee" / "v000002.json"));

  // 3. The restart finishes the update from the store.
  start();
  ASSERT_TRUE(waitFor([&] { return seen_.has(2); }));
  const kitt::primitive_t v2 = latest();
  EXPECT_TRUE(fs::exists(store_ / "models" / "ee" / "v000002.json"));
  {
    // Same inputs, same model as an uninterrupted refinement in this process.
    const PrimitiveModel m1 = readModelFile(store_ / "models" / "ee" / "v000001.json");
    const Demonstration d = fromMessage(c1);
    const RefinementResult direct = refine(m1.hmm, toSequence(d), 3.0, RefinementConfig{});
    const PrimitiveModel m2 = readModelFile(store_ / "models" / "ee" / "v000002.json");
    EXPECT_EQ(m2.hmm.log_likelihood, direct.model.log_likelihood);
  }

  // 4. kill -9 from outside as soon as the next correction is on disk (the update is running).
  const auto c2 = correction(v2, "corr-2", 0.03);
  lcm_->publish(channels::kDemonstration, &c2);
  ASSERT_TRUE(waitFor([&] { return files(store_ / "demos", ".json") == 7; }));
  killNow();
  start();
  ASSERT_TRUE(waitFor([&] { return seen_.has(3); }));
  const kitt::primitive_t v3 = latest();
  killNow();

  // 5. Crash after the model is written: the restart must not learn the correction twice.
  start("after-model-written");
  ASSERT_TRUE(waitFor([&] { return seen_.has(3); }));
  const auto c3 = correction(v3, "corr-3", 0.02);
  lcm_->publish(channels::kDemonstration, &c3);
  waitExit();
  ASSERT_TRUE(learner_.killedBy(SIGKILL)) << learner_.describeExit();
  start();
  ASSERT_TRUE(waitFor([&] { return seen_.has(4); }));
  // Another message round trip, so that a wrongly repeated update would have had time to show.
  const auto reset_probe = correction(v3, "corr-3", 0.02);  // same id: ignored
  lcm_->publish(channels::kDemonstration, &reset_probe);
  ASSERT_TRUE(waitFor([&] { return seen_.statuses > 3; }));
  EXPECT_FALSE(seen_.has(5));
  EXPECT_FALSE(fs::exists(store_ / "models" / "ee" / "v000005.json"));
  EXPECT_EQ(files(store_ / "models" / "ee", ".json"), 4);

  // A clean stop exits with 0.
  learner_.signal(SIGTERM);
  waitExit();
  EXPECT_TRUE(learner_.exitedWith(0)) << learner_.describeExit();
}

}  // namespace
}  // namespace kitt::learner
