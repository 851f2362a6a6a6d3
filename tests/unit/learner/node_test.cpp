// LearnerNode in-process on memq://: batch fit, refinement, teaching by a first refinement,
// rejection with a reason, restart (republish, corrupted newest model, pending work), params.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "kitt/core/channels.hpp"
#include "kitt/learner/learner_node.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/learner/refinement.hpp"
#include "synthetic.hpp"

namespace kitt::learner {
namespace {

namespace fs = std::filesystem;

struct Collector {
  std::vector<kitt::teach_reply_t> replies;
  void onReply(const lcm::ReceiveBuffer*, const std::string&, const kitt::teach_reply_t* m) {
    replies.push_back(*m);
  }
  std::vector<kitt::primitive_t> primitives;
  std::vector<kitt::learner_status_t> statuses;
  void onPrimitive(const lcm::ReceiveBuffer*, const std::string&, const kitt::primitive_t* m) {
    primitives.push_back(*m);
  }
  void onStatus(const lcm::ReceiveBuffer*, const std::string&, const kitt::learner_status_t* m) {
    statuses.push_back(*m);
  }
  bool sawEvent(const std::string& text) const {
    for (const auto& s : statuses) {
      if (s.event.find(text) != std::string::npos) return true;
    }
    return false;
  }
  const kitt::primitive_t* version(const std::string& name, int v) const {
    for (const auto& p : primitives) {
      if (p.name == name && p.version == v) return &p;
    }
    return nullptr;
  }
};

kitt::demonstration_t toMessage(const Sequence& s, const std::string& id,
                                const std::string& primitive, int8_t kind, int base_version = 0,
                                double correction_start = -1.0) {
  kitt::demonstration_t m;
  m.utime = 1;
  m.id = id;
  m.primitive = primitive;
  m.kind = kind;
  m.base_version = base_version;
  m.source = "test";
  m.point_in_link[0] = m.point_in_link[1] = m.point_in_link[2] = 0.0;
  m.correction_start = correction_start;
  m.sample_period = 0.01;
  m.num_samples = static_cast<int32_t>(s.x.cols());
  m.num_dims = static_cast<int32_t>(s.x.rows());
  m.dim_names = {"x", "y", "z"};
  m.dim_names.resize(static_cast<size_t>(m.num_dims));
  for (Eigen::Index k = 0; k < s.x.cols(); ++k) {
    m.t.push_back(s.t(k));
    m.position.emplace_back(s.x.col(k).data(), s.x.col(k).data() + s.x.rows());
  }
  return m;
}

kitt::teach_command_t command(int8_t c, const std::string& primitive, int seq) {
  kitt::teach_command_t m;
  m.utime = 1;
  m.sequence = seq;
  m.command = c;
  m.primitive = primitive;
  m.num_params = 0;
  return m;
}

kitt::teach_command_t setParams(int seq, const std::vector<std::string>& names,
                                const std::vector<double>& values) {
  kitt::teach_command_t m = command(kitt::teach_command_t::SET_PARAMS, "", seq);
  m.param_names = names;
  m.param_values = values;
  m.num_params = static_cast<int32_t>(names.size());
  return m;
}

Sequence trajectoryAsSequence(const kitt::primitive_t& p) {
  Sequence s;
  s.x.resize(p.dim, p.num_samples);
  s.t.resize(p.num_samples);
  for (int k = 0; k < p.num_samples; ++k) {
    s.t(k) = k * p.sample_period;
    for (int d = 0; d < p.dim; ++d) s.x(d, k) = p.position[static_cast<size_t>(k)][static_cast<size_t>(d)];
  }
  return s;
}

class Node : public ::testing::Test {
 protected:
  void SetUp() override {
    store_ = fs::temp_directory_path() /
             ("kitt_learner_node_" + std::to_string(::getpid()) + "_" +
              ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(store_);
    lcm_.subscribe(channels::kPrimitive, &Collector::onPrimitive, &seen_);
    lcm_.subscribe(channels::kLearnerStatus, &Collector::onStatus, &seen_);
    lcm_.subscribe(channels::kTeachReply, &Collector::onReply, &seen_);
  }
  void TearDown() override { fs::remove_all(store_); }

  std::unique_ptr<LearnerNode> start() {
    LearnerNodeConfig config;
    config.store = store_;
    return std::make_unique<LearnerNode>(lcm_, config);
  }

  // Handles messages and polls the node until done() or a 60 s deadline (no sleeps: the
  // LCM wait returns on the next message).
  template <typename Done>
  bool pump(LearnerNode& node, Done done) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < deadline) {
      lcm_.handleTimeout(2);
      utime_ += 10'000;
      node.poll(utime_);
      if (done()) {
        // Dispatch what the last poll published (memq delivers on the next handle).
        while (lcm_.handleTimeout(0) > 0) {
        }
        return true;
      }
    }
    return false;
  }

  void fitBatch(LearnerNode& node) {
    const std::vector<Sequence> demos = test::pickPlaceDemos(5, 7);
    for (size_t k = 0; k < demos.size(); ++k) {
      const auto m = toMessage(demos[k], "ee-batch-" + std::to_string(k), "ee",
                               kitt::demonstration_t::KIND_BATCH);
      lcm_.publish(channels::kDemonstration, &m);
    }
    const auto fit = command(kitt::teach_command_t::FIT, "ee", 1);
    lcm_.publish(channels::kTeachCommand, &fit);
    ASSERT_TRUE(pump(node, [&] { return seen_.version("ee", 1) != nullptr && node.idle(); }));
  }

  // SET_PARAMS @p name = @p value (sequence @p seq), then the same with @p bad (seq + 1);
  // true once the refusal of the bad value has been seen and the node is idle.
  bool setFlagAndRefuse(LearnerNode& node, int seq, const std::string& name, double value,
                        double bad_value) {
    const kitt::teach_command_t set = setParams(seq, {name}, {value});
    lcm_.publish(channels::kTeachCommand, &set);
    kitt::teach_command_t bad = set;
    bad.sequence = seq + 1;
    bad.param_values = {bad_value};
    lcm_.publish(channels::kTeachCommand, &bad);
    char refused[64];
    std::snprintf(refused, sizeof refused, "%s = %g", name.c_str(), bad_value);
    const std::string text = refused;
    return pump(node, [&] { return seen_.sawEvent(text) && node.idle(); });
  }

  // Publishes @p msg (a refinement of ee v1); true once v2 is published and the node is idle.
  bool learnV2(LearnerNode& node, const kitt::demonstration_t& msg) {
    lcm_.publish(channels::kDemonstration, &msg);
    return pump(node, [&] { return seen_.version("ee", 2) != nullptr && node.idle(); });
  }

  // A corrected execution of @p p: 5 cm along y after 3 s.
  kitt::demonstration_t correction(const kitt::primitive_t& p, const std::string& id) {
    Sequence s = trajectoryAsSequence(p);
    for (Eigen::Index k = 0; k < s.t.size(); ++k) {
      const double u = std::clamp((s.t(k) - 3.0) / 2.0, 0.0, 1.0);
      s.x(1, k) += 0.05 * u * u * (3.0 - 2.0 * u);
    }
    return toMessage(s, id, "ee", kitt::demonstration_t::KIND_REFINEMENT, p.version, 3.0);
  }

  lcm::LCM lcm_{"memq://"};
  Collector seen_;
  fs::path store_;
  int64_t utime_ = 0;
};

// Messages carry the robot's clock: a version's PRIMITIVE has the utime of the request it was
// made for (the FIT command's, the refinement demonstration's), also when it is republished at
// the next start; LEARNER_STATUS has the utime of the last LWR_STATUS seen. poll()'s argument
// (a wall clock) only paces the periodic status.
TEST_F(Node, MessagesCarryTheRobotClock) {
  auto node = start();
  kitt::lwr_status_t status{};
  status.utime = 4'321'000;
  lcm_.publish(channels::kLwrStatus, &status);
  const std::vector<Sequence> demos = test::pickPlaceDemos(5, 7);
  for (size_t k = 0; k < demos.size(); ++k) {
    const auto m = toMessage(demos[k], "ee-batch-" + std::to_string(k), "ee",
                             kitt::demonstration_t::KIND_BATCH);
    lcm_.publish(channels::kDemonstration, &m);
  }
  auto fit = command(kitt::teach_command_t::FIT, "ee", 1);
  fit.utime = 7'000'000;
  lcm_.publish(channels::kTeachCommand, &fit);
  ASSERT_TRUE(pump(*node, [&] { return seen_.version("ee", 1) != nullptr && node->idle(); }));
  EXPECT_EQ(seen_.version("ee", 1)->utime, 7'000'000);
  ASSERT_FALSE(seen_.statuses.empty());
  EXPECT_EQ(seen_.statuses.back().utime, 4'321'000);
  auto refinement = correction(*seen_.version("ee", 1), "ee-refine-1");
  refinement.utime = 9'500'000;
  lcm_.publish(channels::kDemonstration, &refinement);
  ASSERT_TRUE(pump(*node, [&] { return seen_.version("ee", 2) != nullptr && node->idle(); }));
  EXPECT_EQ(seen_.version("ee", 2)->utime, 9'500'000);
  // Restarted on the same store: the republished version keeps its time.
  node.reset();
  seen_.primitives.clear();
  node = start();
  ASSERT_TRUE(pump(*node, [&] { return seen_.version("ee", 2) != nullptr; }));
  EXPECT_EQ(seen_.version("ee", 2)->utime, 9'500'000);
}

TEST_F(Node, BatchFitThenRefinement) {
  auto node = start();
  fitBatch(*node);
  const kitt::primitive_t v1 = *seen_.version("ee", 1);
  EXPECT_EQ(v1.num_states, 7);
  EXPECT_EQ(v1.dim, 3);
  EXPECT_DOUBLE_EQ(v1.sample_period, 0.01);
  EXPECT_NEAR(v1.duration, 9.9, 0.6);
  EXPECT_EQ(v1.num_samples, static_cast<int>(std::lround(v1.duration / 0.01)) + 1);
  EXPECT_EQ(v1.position.size(), static_cast<size_t>(v1.num_samples));
  EXPECT_EQ(v1.generation_method, "phase-gmr");
  EXPECT_TRUE(fs::exists(store_ / "models" / "ee" / "v000001.json"));

  const auto corr = correction(v1, "ee-corr-1");
  lcm_.publish(channels::kDemonstration, &corr);
  ASSERT_TRUE(pump(*node, [&] { return seen_.version("ee", 2) != nullptr && node->idle(); }));
  const kitt::primitive_t v2 = *seen_.version("ee", 2);
  ASSERT_EQ(v2.num_samples, v1.num_samples);
  double before = 0.0;
  for (int k = 0; k < v1.num_samples && k * 0.01 < 3.0 - 1e-9; ++k) {
    for (int d = 0; d < 3; ++d) {
      before = std::max(before, std::abs(v2.position[static_cast<size_t>(k)][static_cast<size_t>(d)] -
                                         v1.position[static_cast<size_t>(k)][static_cast<size_t>(d)]));
    }
  }
  EXPECT_LT(before, 1e-12);
  const size_t last = static_cast<size_t>(v1.num_samples - 1);
  EXPECT_NEAR(v2.position[last][1] - v1.position[last][1], 0.025, 0.01);
  EXPECT_EQ(v2.generation_method, "phase-gmr+reference");
  EXPECT_TRUE(seen_.sawEvent("refined ee v1 with ee-corr-1"));
}

TEST_F(Node, AFirstRefinementTeachesANewPrimitive) {
  auto node = start();
  Sequence elbow = test::pickPlaceDemos(1, 3)[0];
  const auto m = toMessage(elbow, "link_4-corr-1", "link_4", kitt::demonstration_t::KIND_REFINEMENT,
                           0, 5.4);
  lcm_.publish(channels::kDemonstration, &m);
  ASSERT_TRUE(pump(*node, [&] { return seen_.version("link_4", 1) != nullptr && node->idle(); }));
  EXPECT_TRUE(seen_.sawEvent("fit link_4 from refinement link_4-corr-1"));
}

TEST_F(Node, InvalidDemonstrationsAreRejectedWithAReasonAndKept) {
  auto node = start();
  Sequence s = test::pickPlaceDemos(1, 3)[0];
  s.x(2, 40) = std::nan("");
  const auto bad = toMessage(s, "bad-1", "ee", kitt::demonstration_t::KIND_REFINEMENT, 0, 1.0);
  lcm_.publish(channels::kDemonstration, &bad);
  const uint8_t garbage[5] = {1, 2, 3, 4, 5};
  lcm_.publish(channels::kDemonstration, garbage, sizeof garbage);
  Sequence shorter = test::pickPlaceDemos(1, 3, 5)[0];
  const auto few = toMessage(shorter, "short-1", "ee", kitt::demonstration_t::KIND_BATCH);
  lcm_.publish(channels::kDemonstration, &few);
  ASSERT_TRUE(pump(*node, [&] { return node->rejectedMessages() == 3 && node->idle(); }));
  EXPECT_TRUE(seen_.sawEvent("rejected demonstration bad-1 of ee: sample 40: z is nan"));
  EXPECT_TRUE(seen_.sawEvent("rejected an undecodable DEMONSTRATION"));
  EXPECT_TRUE(seen_.sawEvent("5 samples, fewer than the 7 states"));
  EXPECT_TRUE(seen_.primitives.empty());
  int rejected_files = 0;
  for (const auto& e : fs::directory_iterator(store_ / "rejected")) {
    rejected_files += e.path().extension() == ".json" ? 1 : 0;
  }
  EXPECT_EQ(rejected_files, 2);
  EXPECT_TRUE(fs::is_empty(store_ / "demos"));
  const auto& last = seen_.statuses.back();
  ASSERT_EQ(last.num_primitives, 1);
  EXPECT_EQ(last.primitives[0].errors, 2);
  EXPECT_NE(last.primitives[0].last_error.find("short-1"), std::string::npos);
}

// Found by fuzz/lcm_messages_fuzz: the store's JSON has no NaN, so a demonstration with a
// non-finite point_in_link (or a batch one with a non-finite correction_start) was stored as null
// and could not be read back (parseDemonstrationJson: "expected a number").
TEST_F(Node, NonFiniteFieldsThatTheStoreCannotKeepAreRejected) {
  auto node = start();
  const Sequence s = test::pickPlaceDemos(1, 3)[0];
  auto point = toMessage(s, "nan-point", "ee", kitt::demonstration_t::KIND_BATCH);
  point.point_in_link[1] = std::nan("");
  lcm_.publish(channels::kDemonstration, &point);
  auto start_time = toMessage(s, "nan-start", "ee", kitt::demonstration_t::KIND_BATCH);
  start_time.correction_start = std::nan("");
  lcm_.publish(channels::kDemonstration, &start_time);
  const auto good = toMessage(s, "good", "ee", kitt::demonstration_t::KIND_BATCH);
  lcm_.publish(channels::kDemonstration, &good);
  ASSERT_TRUE(pump(*node, [&] { return node->rejectedMessages() == 2 && node->idle(); }));
  EXPECT_TRUE(seen_.sawEvent("nan-point of ee: point_in_link is not finite"));
  EXPECT_TRUE(seen_.sawEvent("nan-start of ee: correction_start is not finite"));
  // What was stored reads back.
  int stored = 0;
  for (const auto& e : fs::directory_iterator(store_ / "demos")) {
    EXPECT_NO_THROW(parseDemonstrationJson(readFile(e.path()), e.path().string()));
    ++stored;
  }
  EXPECT_EQ(stored, 1);
}

TEST_F(Node, RestartRepublishesAndSurvivesACorruptedNewestModel) {
  {
    auto node = start();
    fitBatch(*node);
    const auto corr = correction(*seen_.version("ee", 1), "ee-corr-1");
    lcm_.publish(channels::kDemonstration, &corr);
    ASSERT_TRUE(pump(*node, [&] { return seen_.version("ee", 2) != nullptr && node->idle(); }));
  }
  const kitt::primitive_t v1 = *seen_.version("ee", 1);
  const kitt::primitive_t v2_before = *seen_.version("ee", 2);
  // Flip one digit inside v2: the checksum no longer matches.
  const fs::path v2 = store_ / "models" / "ee" / "v000002.json";
  std::string text = readFile(v2);
  const auto pos = text.find("\"duration\": ");
  ASSERT_NE(pos, std::string::npos);
  text[pos + 13] = text[pos + 13] == '9' ? '8' : '9';
  std::ofstream(v2, std::ios::trunc) << text;
  seen_ = Collector{};

  auto node = start();
  // v1 is republished first; the refinement that made the lost v2 is still in the store and is
  // learned again.
  ASSERT_TRUE(pump(*node, [&] { return seen_.version("ee", 2) != nullptr && node->idle(); }));
  ASSERT_EQ(seen_.primitives.size(), 2u);
  EXPECT_EQ(seen_.primitives[0].version, 1);
  EXPECT_EQ(seen_.primitives[0].position, v1.position);
  EXPECT_TRUE(seen_.sawEvent("checksum mismatch"));
  EXPECT_TRUE(seen_.sawEvent("using version 1"));
  EXPECT_TRUE(fs::exists(v2.string() + ".corrupt"));
  EXPECT_TRUE(fs::exists(v2));
  // Deterministic: the re-learned v2 is the v2 that was lost.
  EXPECT_EQ(seen_.version("ee", 2)->position, v2_before.position);
  EXPECT_EQ(seen_.version("ee", 2)->means, v2_before.means);
}

TEST_F(Node, StoredButUnlearnedWorkIsDoneOnStart) {
  {
    auto node = start();
    fitBatch(*node);
  }
  // A refinement that reached the store but was never learned (as after a crash), and a FIT
  // request journal entry.
  Store store(store_);
  const kitt::primitive_t v1 = *seen_.version("ee", 1);
  const auto msg = correction(v1, "ee-corr-offline");
  Demonstration d = fromMessage(msg);
  store.saveDemonstration(d, store.maxSequence() + 1);
  seen_ = Collector{};
  auto node = start();
  ASSERT_TRUE(pump(*node, [&] { return seen_.version("ee", 2) != nullptr && node->idle(); }));
  EXPECT_TRUE(seen_.sawEvent("resuming 1 stored update"));
  EXPECT_TRUE(seen_.sawEvent("refined ee v1 with ee-corr-offline"));
  // Same inputs, same model: the recovered v2 equals a direct refinement.
  const PrimitiveModel m1 = readModelFile(store_ / "models" / "ee" / "v000001.json");
  RefinementConfig rc;
  const RefinementResult direct = refine(m1.hmm, toSequence(d), d.correction_start, rc);
  const PrimitiveModel m2 = readModelFile(store_ / "models" / "ee" / "v000002.json");
  EXPECT_EQ(m2.hmm.log_likelihood, direct.model.log_likelihood);
  EXPECT_EQ((m2.reference->position - direct.reference.position).cwiseAbs().maxCoeff(), 0.0);
}

TEST_F(Node, DuplicateIdsAreLearnedOnceAndParamsAreChecked) {
  auto node = start();
  kitt::teach_command_t set = command(kitt::teach_command_t::SET_PARAMS, "", 5);
  set.param_names = {"eta", "states", "fi"};
  set.param_values = {0.8, 5.0, 7.0};
  set.num_params = 3;
  lcm_.publish(channels::kTeachCommand, &set);
  kitt::teach_command_t bad = command(kitt::teach_command_t::SET_PARAMS, "", 6);
  bad.param_names = {"eta"};
  bad.param_values = {1.5};
  bad.num_params = 1;
  lcm_.publish(channels::kTeachCommand, &bad);
  ASSERT_TRUE(pump(*node, [&] { return seen_.sawEvent("eta = 1.5") && node->idle(); }));
  EXPECT_TRUE(seen_.sawEvent("params: eta 0.800000, states 5"));
  // Only a taken command is echoed (6 was refused).
  EXPECT_EQ(seen_.statuses.back().last_command_sequence, 5);
  const Sequence s = test::pickPlaceDemos(1, 3)[0];
  const auto m = toMessage(s, "same", "link_3", kitt::demonstration_t::KIND_REFINEMENT, 0, 1.0);
  lcm_.publish(channels::kDemonstration, &m);
  lcm_.publish(channels::kDemonstration, &m);
  ASSERT_TRUE(pump(*node, [&] { return seen_.version("link_3", 1) != nullptr && node->idle(); }));
  EXPECT_TRUE(seen_.sawEvent("id already stored"));
  EXPECT_EQ(seen_.version("link_3", 1)->num_states, 5);
  EXPECT_EQ(seen_.version("link_3", 2), nullptr);
  // RESET forgets the primitive but keeps its files.
  const auto reset = command(kitt::teach_command_t::RESET, "link_3", 7);
  lcm_.publish(channels::kTeachCommand, &reset);
  ASSERT_TRUE(pump(*node, [&] { return seen_.sawEvent("reset link_3") && node->idle(); }));
  EXPECT_FALSE(fs::exists(store_ / "models" / "link_3"));
  EXPECT_FALSE(fs::is_empty(store_ / "reset"));
}

// TEACH_REPLY: FIT, RESET and SET_PARAMS answered once each, taken or refused with a reason naming
// what was refused; a resend gets the same reply and is not acted on twice; the controller's
// commands are left to the controller; SET_PARAMS takes effect once stored.
TEST_F(Node, RepliesOncePerCommandAndAnswersResendsWithoutActingTwice) {
  auto node = start();
  const size_t before = seen_.replies.size();
  auto answered = [&](size_t n) {
    return pump(*node, [&] { return seen_.replies.size() >= before + n && node->idle(); });
  };
  const auto early = command(kitt::teach_command_t::FIT, "ee", 20);
  lcm_.publish(channels::kTeachCommand, &early);
  ASSERT_TRUE(answered(1));
  EXPECT_EQ(seen_.replies.back().receiver, "learner");
  EXPECT_EQ(seen_.replies.back().result, kitt::teach_reply_t::REFUSED);
  EXPECT_EQ(seen_.replies.back().reason, "no batch demonstrations of primitive 'ee' stored");
  const auto reset = command(kitt::teach_command_t::RESET, "no_such_primitive", 21);
  lcm_.publish(channels::kTeachCommand, &reset);
  ASSERT_TRUE(answered(2));
  EXPECT_EQ(seen_.replies.back().result, kitt::teach_reply_t::REFUSED);
  EXPECT_NE(seen_.replies.back().reason.find("unknown primitive 'no_such_primitive'"),
            std::string::npos);
  // Controller commands: no reply from the learner.
  const auto home = command(kitt::teach_command_t::HOME, "", 22);
  lcm_.publish(channels::kTeachCommand, &home);
  const kitt::teach_command_t set = setParams(23, {"fi", "states"}, {6.0, 0.5});
  lcm_.publish(channels::kTeachCommand, &set);
  ASSERT_TRUE(answered(3));
  EXPECT_EQ(seen_.replies.back().sequence, 23);
  EXPECT_EQ(seen_.replies.back().result, kitt::teach_reply_t::REFUSED);
  EXPECT_NE(seen_.replies.back().reason.find("states = 0.5"), std::string::npos);
  EXPECT_NE(seen_.replies.back().reason.find("expected an integer 1..100"), std::string::npos);
  EXPECT_EQ(seen_.replies.back().params, std::vector<std::string>{"states"});
  const kitt::teach_command_t only_controller = setParams(24, {"fi"}, {6.0});
  lcm_.publish(channels::kTeachCommand, &only_controller);
  ASSERT_TRUE(answered(4));
  EXPECT_EQ(seen_.replies.back().result, kitt::teach_reply_t::IGNORED);
  EXPECT_EQ(seen_.statuses.back().last_command_sequence, -1);  // nothing taken yet
  // Five batch demonstrations, then FIT: taken; three copies of it: the same reply, one fit.
  const std::vector<Sequence> demos = test::pickPlaceDemos(5, 7);
  for (size_t k = 0; k < demos.size(); ++k) {
    const auto m = toMessage(demos[k], "ee-batch-" + std::to_string(k), "ee",
                             kitt::demonstration_t::KIND_BATCH);
    lcm_.publish(channels::kDemonstration, &m);
  }
  const auto fit = command(kitt::teach_command_t::FIT, "ee", 25);
  for (int k = 0; k < 3; ++k) lcm_.publish(channels::kTeachCommand, &fit);
  ASSERT_TRUE(pump(*node, [&] { return seen_.version("ee", 1) != nullptr && node->idle(); }));
  ASSERT_EQ(seen_.replies.size(), before + 7);
  for (size_t k = before + 4; k < before + 7; ++k) {
    EXPECT_EQ(seen_.replies[k].sequence, 25);
    EXPECT_EQ(seen_.replies[k].result, kitt::teach_reply_t::TAKEN);
    EXPECT_EQ(seen_.replies[k].reason, "fit ee queued");
  }
  EXPECT_EQ(node->repeatedCommands(), 2);
  EXPECT_EQ(seen_.version("ee", 2), nullptr);
  EXPECT_FALSE(fs::exists(store_ / "models" / "ee" / "v000002.json"));
  EXPECT_EQ(seen_.statuses.back().last_command_sequence, 25);
  // SET_PARAMS that cannot be stored (params.json is a folder): refused, not in effect.
  fs::create_directories(store_ / "params.json" / "blocked");
  const kitt::teach_command_t states = setParams(26, {"states"}, {5.0});
  lcm_.publish(channels::kTeachCommand, &states);
  ASSERT_TRUE(answered(8));
  EXPECT_EQ(seen_.replies.back().result, kitt::teach_reply_t::REFUSED);
  EXPECT_EQ(seen_.replies.back().reason.rfind("not stored: ", 0), 0u) << seen_.replies.back().reason;
  EXPECT_EQ(seen_.statuses.back().last_command_sequence, 25);
  fs::remove_all(store_ / "params.json");
  // SET_PARAMS taken: its names listed, stored, in effect (states still 7).
  const kitt::teach_command_t eta = setParams(27, {"eta", "fi"}, {0.25, 6.0});
  lcm_.publish(channels::kTeachCommand, &eta);
  ASSERT_TRUE(answered(9));
  EXPECT_EQ(seen_.replies.back().result, kitt::teach_reply_t::TAKEN);
  EXPECT_EQ(seen_.replies.back().params, std::vector<std::string>{"eta"});
  EXPECT_EQ(seen_.replies.back().reason, "params: eta 0.250000, states 7, mixtures 1, splice on");
  EXPECT_NE(readFile(store_ / "params.json").find("0.25"), std::string::npos);
}

// PRIMITIVE_REQUEST (a restarted controller's): the newest version of every primitive again.
TEST_F(Node, RepublishesTheNewestVersionsOnRequest) {
  auto node = start();
  fitBatch(*node);
  const size_t published = seen_.primitives.size();
  kitt::primitive_request_t request{};
  request.requester = "controller";
  request.reason = "start";
  lcm_.publish(channels::kPrimitiveRequest, &request);
  ASSERT_TRUE(pump(*node, [&] { return seen_.primitives.size() > published && node->idle(); }));
  ASSERT_EQ(seen_.primitives.size(), published + 1);
  const kitt::primitive_t& again = seen_.primitives.back();
  EXPECT_EQ(again.name, "ee");
  EXPECT_EQ(again.version, 1);
  EXPECT_EQ(again.position, seen_.version("ee", 1)->position);
  EXPECT_TRUE(seen_.sawEvent("republishing ee for controller (start)"));
}

// SET_PARAMS splice 0: the refined version's reference is the new model's own generation (the
// paper's mechanism without the splice), and the setting is stored; a value other than 0 or 1
// is refused.
TEST_F(Node, WithoutTheSpliceTheReferenceIsTheModelsGeneration) {
  auto node = start();
  fitBatch(*node);
  ASSERT_TRUE(setFlagAndRefuse(*node, 20, "splice", 0.0, 0.5));
  EXPECT_TRUE(seen_.sawEvent("splice off"));
  EXPECT_FALSE(Store(store_).loadParams().splice);
  const auto msg = correction(*seen_.version("ee", 1), "ee-corr-raw");
  ASSERT_TRUE(learnV2(*node, msg));
  const Demonstration d = fromMessage(msg);
  const PrimitiveModel m1 = readModelFile(store_ / "models" / "ee" / "v000001.json");
  const PrimitiveModel m2 = readModelFile(store_ / "models" / "ee" / "v000002.json");
  RefinementConfig raw;
  raw.eta = Store(store_).loadParams().eta;
  raw.splice_reference = false;
  const RefinementResult expected = refine(m1.hmm, toSequence(d), d.correction_start, raw);
  ASSERT_TRUE(m2.reference.has_value());
  EXPECT_EQ((m2.reference->position - expected.reference.position).cwiseAbs().maxCoeff(), 0.0);
  RefinementConfig spliced = raw;
  spliced.splice_reference = true;
  const RefinementResult with = refine(m1.hmm, toSequence(d), d.correction_start, spliced);
  EXPECT_GT((with.reference.position - expected.reference.position).cwiseAbs().maxCoeff(), 1e-4);
}

// SET_PARAMS raw 1: the refined version is the raw refinement (no splice, no end anchor, no
// stored reference: the published reference is the refined model's own generation); a
// correction whose start is unknown gets it from correctionStart(); the motion before the
// correction stays within the raw path's goal of 2 mm. A value other than 0 or 1 is refused.
TEST_F(Node, RawRefinementPublishesTheRefinedModelsGeneration) {
  auto node = start();
  fitBatch(*node);
  ASSERT_TRUE(setFlagAndRefuse(*node, 30, "raw", 1.0, 2.0));
  EXPECT_TRUE(seen_.sawEvent("splice on, raw on"));
  EXPECT_TRUE(Store(store_).loadParams().raw);
  const kitt::primitive_t v1 = *seen_.version("ee", 1);
  auto msg = correction(v1, "ee-corr-unknown-start");
  msg.correction_start = -1.0;
  ASSERT_TRUE(learnV2(*node, msg));
  const PrimitiveModel m1 = readModelFile(store_ / "models" / "ee" / "v000001.json");
  const PrimitiveModel m2 = readModelFile(store_ / "models" / "ee" / "v000002.json");
  EXPECT_FALSE(m2.reference.has_value());
  // The correction (5 cm along y, smoothstep over 2 s from 3 s) exceeds 1 mm at 3.16 s.
  EXPECT_NEAR(m2.correction_start, 3.16, 0.005);
  const Demonstration d = fromMessage(msg);
  RefinementConfig raw;
  raw.eta = Store(store_).loadParams().eta;
  raw.raw = true;
  const RefinementResult expected = refine(m1.hmm, toSequence(d), m2.correction_start, raw);
  EXPECT_EQ(m2.hmm.log_likelihood, expected.model.log_likelihood);
  const kitt::primitive_t& v2 = *seen_.version("ee", 2);
  ASSERT_EQ(v2.num_samples, v1.num_samples);
  const Sequence a = trajectoryAsSequence(v1), b = trajectoryAsSequence(v2);
  double before = 0.0;
  for (Eigen::Index k = 0; k < a.t.size() && a.t(k) < 3.0; ++k) {
    before = std::max(before, (b.x.col(k) - a.x.col(k)).norm());
  }
  EXPECT_LT(before, 0.13e-3);  // measured 0.063 mm
  // The end moves by eta of the 5 cm (measured 24.7 mm for eta 0.5; the goal's +- 20 %).
  const Eigen::Index n = a.t.size() - 1;
  EXPECT_NEAR(b.x(1, n) - a.x(1, n), raw.eta * 0.05, 0.2 * raw.eta * 0.05);
}

}  // namespace
}  // namespace kitt::learner
