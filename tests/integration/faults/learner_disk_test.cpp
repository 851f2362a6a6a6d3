// kitt-learner's store on a full or read-only disk: a small tmpfs mounted in a private mount
// namespace (root may write to any file, so chmod would not stop it; a full tmpfs and a
// read-only remount do). The real process runs over udpm in a private network namespace.
// Asserted: a clear error on LEARNER_STATUS naming the cause, the learner keeps running and
// serving the previous model, nothing in the store is torn (every model and demonstration
// parses, no temporary file is left), and once there is space again a resent correction is
// learned.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <sys/mount.h>
#include <sys/statvfs.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "fault_support.hpp"
#include "kitt/harness/bus_relay.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/learner/demonstration.hpp"
#include "kitt/learner/learner_node.hpp"
#include "kitt/learner/model_file.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::faults {
namespace {

namespace fs = std::filesystem;

constexpr double kStart[3] = {-0.45, -0.20, 0.05};

uint64_t freeBytes(const fs::path& p) {
  struct statvfs s {};
  if (::statvfs(p.c_str(), &s) != 0) return 0;
  return static_cast<uint64_t>(s.f_bavail) * s.f_frsize;
}

// Appends to @p path until at most @p leave bytes are free (4 KiB pages; 0: full).
void fill(const fs::path& path, uint64_t leave) {
  std::ofstream out(path, std::ios::binary | std::ios::app);
  const std::string chunk(4096, 'x');
  while (freeBytes(path.parent_path()) > leave) {
    out.write(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    out.flush();
    if (!out) break;
  }
}

std::string readAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

class LearnerDisk : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    ASSERT_TRUE(enterPrivateMounts(&why)) << why;
    ASSERT_TRUE(enterPrivateNetwork(&why)) << why;
    dir_ = freshTempDir("kitt_faults_learner_disk");
    disk_ = fs::path(dir_) / "disk";
    fs::create_directories(disk_);
    ASSERT_EQ(::mount("tmpfs", disk_.c_str(), "tmpfs", 0, "size=2m"), 0) << std::strerror(errno);
    mounted_ = true;
    store_ = disk_ / "store";
    // A lossless bus: a message sent once is a message received (no resend in these tests).
    relay_ = std::make_unique<harness::BusRelay>();
    lcm_ = std::make_unique<lcm::LCM>(relay_->url());
    ASSERT_TRUE(lcm_->good());
    bus_ = std::make_unique<BusMonitor>(*lcm_);
  }
  void TearDown() override {
    learner_.reset();
    if (mounted_) ::umount2(disk_.c_str(), MNT_DETACH);
    if (!HasFailure()) fs::remove_all(dir_);
  }

  void start() {
    // Only this test's connection left on the relay and all written to it, then read.
    ASSERT_TRUE(waitFor(*lcm_, [&] { return relay_->settled(1); }, 10.0));
    while (lcm_->handleTimeout(0) > 0) {
    }
    bus_->primitives.clear();
    bus_->learner_events.clear();
    bus_->learner_statuses = 0;
    learner_ = std::make_unique<Child>();
    learner_->start("kitt-learner",
                    {test::binDir() + "/kitt-learner", "--store", store_.string(), "--lcm-url",
                     relay_->url()},
                    dir_ + "/learner." + std::to_string(++starts_) + ".log",
                    {.lcm_url = relay_->url()});
    ASSERT_TRUE(wait([&] { return bus_->learner_statuses > 0; }, 30.0))
        << "kitt-learner did not start\n" << learner_->output();
  }

  bool wait(const std::function<bool()>& done, double timeout_s) {
    return waitFor(*lcm_, done, timeout_s, [&] { return !learner_->running(); });
  }

  // v1 from five batch demonstrations; returns its PRIMITIVE.
  kitt::primitive_t fitV1() {
    for (int k = 0; k < 5; ++k) {
      const kitt::demonstration_t d =
          batchDemonstration("batch-" + std::to_string(k), k, 600, kStart);
      lcm_->publish(channels::kDemonstration, &d);
    }
    sendCommand(*lcm_, 1, kitt::teach_command_t::FIT, "ee");
    EXPECT_TRUE(wait([&] { return bus_->primitiveVersion("ee") == 1; }, 60.0))
        << learner_->output();
    return bus_->primitives.empty() ? kitt::primitive_t{} : bus_->primitives.back();
  }

  // The error event of the learner that contains @p text (empty when none came in time).
  std::string errorEvent(const std::string& text) {
    std::string found;
    wait([&] {
      for (const auto& e : bus_->learner_events) {
        if (e.find(text) != std::string::npos) found = e;
      }
      return !found.empty();
    }, 20.0);
    return found;
  }

  // Nothing torn: every model and demonstration parses, no temporary file is left.
  void expectStoreIntact(int demos, int models) {
    EXPECT_EQ(countTemporaries(store_), 0);
    int n = 0;
    for (const auto& e : fs::directory_iterator(store_ / "demos")) {
      EXPECT_NO_THROW(learner::parseDemonstrationJson(learner::readFile(e.path()),
                                                      e.path().string()));
      ++n;
    }
    EXPECT_EQ(n, demos);
    int m = 0;
    for (const auto& e : fs::directory_iterator(store_ / "models" / "ee")) {
      EXPECT_EQ(e.path().extension(), ".json") << e.path();
      EXPECT_NO_THROW(learner::readModelFile(e.path())) << e.path();
      ++m;
    }
    EXPECT_EQ(m, models);
  }

  std::string dir_;
  fs::path disk_;
  fs::path store_;
  bool mounted_ = false;
  std::unique_ptr<harness::BusRelay> relay_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<BusMonitor> bus_;
  std::unique_ptr<Child> learner_;
  int starts_ = 0;
};

TEST_F(LearnerDisk, FullDiskIsAClearErrorAndTheModelStaysIntact) {
  ASSERT_NO_FATAL_FAILURE(start());
  const kitt::primitive_t v1 = fitV1();
  ASSERT_EQ(v1.version, 1);
  const fs::path v1_file = store_ / "models" / "ee" / "v000001.json";
  const std::string v1_bytes = readAll(v1_file);

  // Full: nothing can be stored.
  fill(disk_ / "filler", 0);
  const kitt::demonstration_t c1 = refinementOf(v1, "correction-1", 0.04, 1.5);
  lcm_->publish(channels::kDemonstration, &c1);
  const std::string demo_error = errorEvent("DEMONSTRATION not taken");
  EXPECT_NE(demo_error.find("No space left on device"), std::string::npos) << demo_error;
  sendCommand(*lcm_, 2, kitt::teach_command_t::FIT, "ee");
  const std::string fit_error = errorEvent("TEACH_COMMAND not taken");
  EXPECT_NE(fit_error.find("No space left on device"), std::string::npos) << fit_error;
  std::printf("full disk: '%s'; '%s'\n", demo_error.c_str(), fit_error.c_str());
  EXPECT_TRUE(learner_->running());
  expectStoreIntact(5, 1);
  EXPECT_EQ(readAll(v1_file), v1_bytes);
  EXPECT_EQ(countFiles(store_ / "jobs", ".json"), 0);

  // A restart on the full disk still serves v1.
  learner_->kill9();
  ASSERT_NO_FATAL_FAILURE(start());
  ASSERT_TRUE(wait([&] { return bus_->primitiveVersion("ee") == 1; }, 30.0)) << learner_->output();
  EXPECT_EQ(bus_->primitives.front().position, v1.position);

  // Space again: the resent correction is learned.
  fs::remove(disk_ / "filler");
  lcm_->publish(channels::kDemonstration, &c1);
  ASSERT_TRUE(wait([&] { return bus_->primitiveVersion("ee") == 2; }, 60.0)) << learner_->output();
  expectStoreIntact(6, 2);
  EXPECT_EQ(readAll(v1_file), v1_bytes);
  EXPECT_TRUE(learner_->stop());
  EXPECT_TRUE(learner_->exitedWith(0)) << learner_->output();
}

TEST_F(LearnerDisk, DiskFullWhileTheModelIsWrittenKeepsTheCorrection) {
  ASSERT_NO_FATAL_FAILURE(start());
  const kitt::primitive_t v1 = fitV1();
  ASSERT_EQ(v1.version, 1);
  const fs::path v1_file = store_ / "models" / "ee" / "v000001.json";
  const std::string v1_bytes = readAll(v1_file);

  // Room for the correction's file, not for the new model's.
  const kitt::demonstration_t c1 = refinementOf(v1, "correction-1", 0.04, 1.5);
  const size_t demo_size = learner::formatDemonstrationJson(learner::fromMessage(c1), 99).size();
  fill(disk_ / "filler", demo_size + 4096);
  lcm_->publish(channels::kDemonstration, &c1);
  const std::string error = errorEvent("update of ee failed");
  EXPECT_NE(error.find("No space left on device"), std::string::npos) << error;
  EXPECT_NE(error.find("redone at the next start"), std::string::npos) << error;
  std::printf("disk full at the model write: '%s'\n", error.c_str());
  ASSERT_TRUE(learner_->running()) << learner_->output();
  EXPECT_EQ(readAll(v1_file), v1_bytes);
  EXPECT_EQ(countTemporaries(store_), 0);
  // The correction is kept as work still to do (not rejected: it was valid).
  EXPECT_EQ(countFiles(store_ / "demos", ".json"), 6);
  EXPECT_EQ(countFiles(store_ / "rejected", ".json"), 0);

  // Space again; a restart finishes the update.
  fs::remove(disk_ / "filler");
  learner_->kill9();
  ASSERT_NO_FATAL_FAILURE(start());
  ASSERT_TRUE(wait([&] { return bus_->primitiveVersion("ee") == 2; }, 60.0)) << learner_->output();
  EXPECT_EQ(bus_->primitives.front().version, 1);
  expectStoreIntact(6, 2);
  // The premise: the refined model's file does not fit where the correction's did.
  EXPECT_GT(fs::file_size(store_ / "models" / "ee" / "v000002.json"), demo_size + 2 * 4096);
  EXPECT_TRUE(learner_->stop());
}

TEST_F(LearnerDisk, DiskFullWhileTheFitIsWrittenKeepsTheRequest) {
  ASSERT_NO_FATAL_FAILURE(start());
  const kitt::primitive_t v1 = fitV1();
  ASSERT_EQ(v1.version, 1);
  const std::string v1_bytes = readAll(store_ / "models" / "ee" / "v000001.json");
  // One page left: the FIT request's file fits, the model's does not.
  fill(disk_ / "filler", 4096);
  sendCommand(*lcm_, 2, kitt::teach_command_t::FIT, "ee");
  const std::string error = errorEvent("update of ee failed");
  EXPECT_NE(error.find("No space left on device"), std::string::npos) << error;
  ASSERT_TRUE(learner_->running()) << learner_->output();
  EXPECT_EQ(countFiles(store_ / "jobs", ".json"), 1);
  EXPECT_EQ(countTemporaries(store_), 0);
  EXPECT_EQ(readAll(store_ / "models" / "ee" / "v000001.json"), v1_bytes);

  fs::remove(disk_ / "filler");
  learner_->kill9();
  ASSERT_NO_FATAL_FAILURE(start());
  ASSERT_TRUE(wait([&] { return bus_->primitiveVersion("ee") == 2; }, 60.0)) << learner_->output();
  EXPECT_EQ(bus_->primitives.front().version, 1);
  EXPECT_EQ(countFiles(store_ / "jobs", ".json"), 0);
  expectStoreIntact(5, 2);
  EXPECT_TRUE(learner_->stop());
}

TEST_F(LearnerDisk, ReadOnlyStoreIsAClearErrorAndServesThePreviousModel) {
  ASSERT_NO_FATAL_FAILURE(start());
  const kitt::primitive_t v1 = fitV1();
  ASSERT_EQ(v1.version, 1);
  const fs::path v1_file = store_ / "models" / "ee" / "v000001.json";
  const std::string v1_bytes = readAll(v1_file);

  ASSERT_EQ(::mount(nullptr, disk_.c_str(), nullptr, MS_REMOUNT | MS_RDONLY, nullptr), 0)
      << std::strerror(errno);
  const kitt::demonstration_t c1 = refinementOf(v1, "correction-1", 0.04, 1.5);
  lcm_->publish(channels::kDemonstration, &c1);
  const std::string demo_error = errorEvent("DEMONSTRATION not taken");
  EXPECT_NE(demo_error.find("Read-only file system"), std::string::npos) << demo_error;
  sendCommand(*lcm_, 2, kitt::teach_command_t::FIT, "ee");
  const std::string fit_error = errorEvent("TEACH_COMMAND not taken");
  EXPECT_NE(fit_error.find("Read-only file system"), std::string::npos) << fit_error;
  std::printf("read-only: '%s'; '%s'\n", demo_error.c_str(), fit_error.c_str());
  EXPECT_TRUE(learner_->running());

  // A restart on the read-only store serves v1.
  learner_->kill9();
  ASSERT_NO_FATAL_FAILURE(start());
  ASSERT_TRUE(wait([&] { return bus_->primitiveVersion("ee") == 1; }, 30.0)) << learner_->output();
  EXPECT_EQ(bus_->primitives.front().position, v1.position);

  ASSERT_EQ(::mount(nullptr, disk_.c_str(), nullptr, MS_REMOUNT, nullptr), 0)
      << std::strerror(errno);
  expectStoreIntact(5, 1);
  EXPECT_EQ(readAll(v1_file), v1_bytes);
  lcm_->publish(channels::kDemonstration, &c1);
  ASSERT_TRUE(wait([&] { return bus_->primitiveVersion("ee") == 2; }, 60.0)) << learner_->output();
  expectStoreIntact(6, 2);
  EXPECT_TRUE(learner_->stop());
  EXPECT_TRUE(learner_->exitedWith(0)) << learner_->output();
}

}  // namespace
}  // namespace kitt::faults
