// ControllerNode on memq://: one LWR_COMMAND per LWR_STATUS echoing its utime; bad statuses are
// answered with the held position and counted; undecodable bytes are counted and not answered;
// TEACH_COMMAND sequences are echoed in TTC_STATUS; TTC_STATUS decimation; PRIMITIVE intake; the
// status handler allocates nothing over a whole corrected execution, the DEMONSTRATION at its
// end included, and that demonstration is the forward kinematics of the recorded configurations.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "kitt/test/fake_plant.hpp"
#include "kitt/codec/codec.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_node.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/test/allocation_counter.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::controller {
namespace {

struct Peer {
  void onRequest(const lcm::ReceiveBuffer*, const std::string&, const kitt::primitive_request_t* m) {
    requests.push_back(*m);
  }
  std::vector<kitt::primitive_request_t> requests;
  void onReply(const lcm::ReceiveBuffer*, const std::string&, const kitt::teach_reply_t* m) {
    replies.push_back(*m);
  }
  void onCommand(const lcm::ReceiveBuffer*, const std::string&, const kitt::lwr_command_t* m) {
    commands.push_back(*m);
  }
  void onTtc(const lcm::ReceiveBuffer*, const std::string&, const kitt::ttc_status_t* m) {
    ttc.push_back(*m);
  }
  std::vector<kitt::lwr_command_t> commands;
  std::vector<kitt::ttc_status_t> ttc;
  std::vector<kitt::teach_reply_t> replies;
};

class NodeTest : public ::testing::Test {
 protected:
  NodeTest()
      : model_(core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7")),
        lcm_("memq://"),
        controller_(model_, defaultParams(7)),
        node_(lcm_, controller_) {
    lcm_.subscribe(channels::kLwrCommand, &Peer::onCommand, &peer_);
    lcm_.subscribe(channels::kTtcStatus, &Peer::onTtc, &peer_);
    lcm_.subscribe(channels::kTeachReply, &Peer::onReply, &peer_);
    lcm_.subscribe(channels::kPrimitiveRequest, &Peer::onRequest, &peer_);
    status_.resize(7);
    status_.q << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
  }

  void drain() {
    while (lcm_.handleTimeout(0) > 0) {
    }
  }
  void send(const kitt::lwr_status_t& m) {
    lcm_.publish(channels::kLwrStatus, &m);
    drain();
  }
  // A driver that follows: its set-point is where the arm stands.
  kitt::lwr_status_t statusMsg(int64_t utime) {
    status_.utime = utime;
    status_.q_cmd = status_.q;
    kitt::lwr_status_t m;
    codec::encodeStatus(status_, m);
    return m;
  }

  core::KinematicModel model_;
  lcm::LCM lcm_;
  Controller controller_;
  ControllerNode node_;
  Peer peer_;
  core::RobotStatus status_;
};

// --command-delay (for drake-iiwa-driver, which ends itself on a command within 250 ms of its
// first status): statuses are stepped, and the first command answers the first status 0.3 s of
// robot time after the first one; a bad delay is named.
TEST_F(NodeTest, TheCommandDelayWithholdsTheFirstCommands) {
  Controller controller(model_, defaultParams(7));
  ControllerNodeConfig config;
  config.channels.command = "DELAYED_COMMAND";  // beside the fixture's node, which answers all
  config.command_delay = 0.3;
  ControllerNode delayed(lcm_, controller, config);
  Peer delayed_peer;
  lcm_.subscribe("DELAYED_COMMAND", &Peer::onCommand, &delayed_peer);
  for (int64_t t = 5'000'000; t <= 5'400'000; t += 1000) send(statusMsg(t));
  ASSERT_EQ(delayed_peer.commands.size(), 101u);
  EXPECT_EQ(delayed_peer.commands.front().utime, 5'300'000);
  EXPECT_EQ(delayed.stats().commands_withheld, 300);
  EXPECT_EQ(delayed.stats().statuses, 401);
  EXPECT_EQ(peer_.commands.size(), 401u) << "without the delay every status is answered";
  config.command_delay = -1.0;
  KITT_EXPECT_THROW_MSG(ControllerNode(lcm_, controller, config), "--command-delay = -1");
}

TEST_F(NodeTest, AnswersEveryStatusAndHoldsOnBadInput) {
  send(statusMsg(1000));
  ASSERT_EQ(peer_.commands.size(), 1u);
  EXPECT_EQ(peer_.commands[0].utime, 1000);
  EXPECT_EQ(peer_.commands[0].num_joints, 7);
  EXPECT_EQ(peer_.commands[0].num_torques, 0);
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(peer_.commands[0].joint_position[static_cast<size_t>(j)], status_.q(j));
  }
  // NaN in a measured position: held, counted.
  kitt::lwr_status_t bad = statusMsg(2000);
  bad.joint_position_measured[3] = std::nan("");
  send(bad);
  ASSERT_EQ(peer_.commands.size(), 2u);
  EXPECT_EQ(peer_.commands[1].utime, 2000);
  EXPECT_EQ(peer_.commands[1].joint_position, peer_.commands[0].joint_position);
  // Wrong joint count: held, counted.
  kitt::lwr_status_t short_msg = statusMsg(3000);
  short_msg.num_joints = 6;
  short_msg.joint_position_measured.resize(6);
  short_msg.joint_velocity_estimated.resize(6);
  short_msg.joint_position_commanded.resize(6);
  short_msg.joint_position_ipo.resize(6);
  short_msg.joint_torque_measured.resize(6);
  short_msg.joint_torque_commanded.resize(6);
  short_msg.joint_torque_external.resize(6);
  send(short_msg);
  ASSERT_EQ(peer_.commands.size(), 3u);
  EXPECT_EQ(peer_.commands[2].utime, 3000);
  // Garbage bytes: nothing to echo, counted.
  const uint8_t garbage[5] = {1, 2, 3, 4, 5};
  lcm_.publish(channels::kLwrStatus, garbage, sizeof(garbage));
  drain();
  EXPECT_EQ(peer_.commands.size(), 3u);
  EXPECT_EQ(node_.stats().undecodable, 1);
  EXPECT_EQ(controller_.counters().rejected_inputs, 2);
  send(statusMsg(4000));
  ASSERT_FALSE(peer_.ttc.empty());
  EXPECT_EQ(peer_.ttc.back().rejected_inputs, 3);
  EXPECT_EQ(peer_.ttc.back().utime, 4000);
  EXPECT_GT(peer_.ttc.back().step_time_ns, 0);
  EXPECT_EQ(peer_.ttc.back().num_stacks, 3);
  EXPECT_EQ(peer_.ttc.back().stack_names[2], "[Tic,Tee]");
  EXPECT_DOUBLE_EQ(peer_.ttc.back().weights[0], 1.0);
}

// Found by fuzz/lcm_messages_fuzz: lcm-gen's decode() threw std::length_error on a negative
// array count (before cmake/KittLcmGuard.cmake), which escaped the status handler (and LCM
// aborts on the next handle()).
TEST_F(NodeTest, StatusesWithCorruptCountsAreCountedAndTheNodeGoesOn) {
  send(statusMsg(1000));
  ASSERT_EQ(peer_.commands.size(), 1u);
  const kitt::lwr_status_t good = statusMsg(2000);
  std::vector<uint8_t> bytes(static_cast<size_t>(good.getEncodedSize()));
  good.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  for (const uint32_t count : {0xffffffffu, 0x80000000u, 0x00100000u}) {
    std::vector<uint8_t> bad = bytes;
    for (int i = 0; i < 4; ++i) bad[static_cast<size_t>(16 + i)] = static_cast<uint8_t>(count >> (24 - 8 * i));
    lcm_.publish(channels::kLwrStatus, bad.data(), static_cast<unsigned>(bad.size()));
    EXPECT_NO_THROW(drain());
  }
  EXPECT_EQ(node_.stats().undecodable, 3);
  EXPECT_EQ(peer_.commands.size(), 1u);
  send(statusMsg(3000));
  ASSERT_EQ(peer_.commands.size(), 2u);
  EXPECT_EQ(peer_.commands[1].utime, 3000);
}

TEST_F(NodeTest, NoCommandBeforeTheFirstValidStatus) {
  kitt::lwr_status_t bad = statusMsg(1000);
  bad.joint_torque_external[0] = std::numeric_limits<double>::infinity();
  send(bad);
  EXPECT_TRUE(peer_.commands.empty());
  send(statusMsg(2000));
  EXPECT_EQ(peer_.commands.size(), 1u);
}

TEST_F(NodeTest, EchoesCommandSequenceAndDecimatesStatus) {
  send(statusMsg(1000));
  const kitt::teach_command_t c = testing::setParams(42, {{"status_decimation", 10}});
  lcm_.publish(channels::kTeachCommand, &c);
  drain();
  peer_.ttc.clear();
  for (int k = 2; k <= 41; ++k) send(statusMsg(k * 1000));
  EXPECT_EQ(peer_.commands.size(), 41u);
  ASSERT_EQ(peer_.ttc.size(), 4u);
  EXPECT_EQ(peer_.ttc.back().last_command_sequence, 42);
  // A rejected command does not change the echoed sequence but is counted.
  const kitt::teach_command_t bad = testing::setParams(43, {{"fs", -1}});
  lcm_.publish(channels::kTeachCommand, &bad);
  drain();
  for (int k = 42; k <= 51; ++k) send(statusMsg(k * 1000));
  EXPECT_EQ(peer_.ttc.back().last_command_sequence, 42);
  EXPECT_EQ(peer_.ttc.back().rejected_inputs, 1);
}

// TEACH_REPLY: one reply per command, taken or refused with a reason naming what was refused; a
// resend (same sequence and content) is answered with the same reply and not acted on twice; the
// learner's commands are left to the learner.
TEST_F(NodeTest, RepliesOncePerCommandAndAnswersResendsWithoutActingTwice) {
  auto command = [&](const kitt::teach_command_t& c) {
    lcm_.publish(channels::kTeachCommand, &c);
    drain();
  };
  // Before any status: refused, saying why.
  command(testing::command(kitt::teach_command_t::HOME, 10));
  ASSERT_EQ(peer_.replies.size(), 1u);
  EXPECT_EQ(peer_.replies[0].result, kitt::teach_reply_t::REFUSED);
  EXPECT_EQ(peer_.replies[0].reason, "no valid LWR_STATUS received yet");
  send(statusMsg(1000));
  command(testing::command(kitt::teach_command_t::EXECUTE, 11, "no_such_primitive"));
  ASSERT_EQ(peer_.replies.size(), 2u);
  const kitt::teach_reply_t refused = peer_.replies[1];
  EXPECT_EQ(refused.sequence, 11);
  EXPECT_EQ(refused.command, kitt::teach_command_t::EXECUTE);
  EXPECT_EQ(refused.receiver, "controller");
  EXPECT_EQ(refused.result, kitt::teach_reply_t::REFUSED);
  EXPECT_NE(refused.reason.find("unknown primitive 'no_such_primitive'"), std::string::npos)
      << refused.reason;
  EXPECT_EQ(refused.utime, 1000);
  // HOME is taken; its resend gets the same reply and is not acted on again (a second HOME
  // while homing would be refused and counted).
  const kitt::teach_command_t home = testing::command(kitt::teach_command_t::HOME, 12);
  command(home);
  ASSERT_EQ(peer_.replies.size(), 3u);
  EXPECT_EQ(peer_.replies[2].result, kitt::teach_reply_t::TAKEN);
  send(statusMsg(2000));
  EXPECT_EQ(peer_.ttc.back().mode, kitt::ttc_status_t::MODE_HOME);
  const int64_t rejected = controller_.counters().rejected_commands;
  command(home);
  command(home);
  ASSERT_EQ(peer_.replies.size(), 5u);
  for (size_t k = 3; k < 5; ++k) {
    EXPECT_EQ(peer_.replies[k].sequence, 12);
    EXPECT_EQ(peer_.replies[k].result, kitt::teach_reply_t::TAKEN);
    EXPECT_EQ(peer_.replies[k].utime, 1000);  // the first reply's, not the current time
  }
  EXPECT_EQ(node_.stats().repeated_commands, 2);
  EXPECT_EQ(node_.stats().replies_published, 3);
  EXPECT_EQ(controller_.counters().rejected_commands, rejected);
  // The same sequence with other content is another command: acted on (here refused: homing).
  command(testing::command(kitt::teach_command_t::TEACH, 12));
  ASSERT_EQ(peer_.replies.size(), 6u);
  EXPECT_EQ(peer_.replies[5].result, kitt::teach_reply_t::REFUSED);
  EXPECT_EQ(peer_.replies[5].reason, "mode HOME forbids TEACH (STOP first)");
  EXPECT_EQ(controller_.counters().rejected_commands, rejected + 1);
  // SET_PARAMS: the controller's names listed; a learner-only one is IGNORED; FIT and RESET are
  // not answered (the learner's).
  command(testing::setParams(13, {{"fi", 6.0}, {"eta", 0.4}}));
  ASSERT_EQ(peer_.replies.size(), 7u);
  EXPECT_EQ(peer_.replies[6].result, kitt::teach_reply_t::TAKEN);
  EXPECT_EQ(peer_.replies[6].params, std::vector<std::string>{"fi"});
  EXPECT_EQ(controller_.params().fi, 6.0);
  command(testing::setParams(14, {{"eta", 0.4}}));
  ASSERT_EQ(peer_.replies.size(), 8u);
  EXPECT_EQ(peer_.replies[7].result, kitt::teach_reply_t::IGNORED);
  EXPECT_EQ(peer_.replies[7].num_params, 0);
  command(testing::command(kitt::teach_command_t::FIT, 15, "ee"));
  command(testing::command(kitt::teach_command_t::RESET, 16, "ee"));
  EXPECT_EQ(peer_.replies.size(), 8u);
  // STOP is always taken.
  command(testing::command(kitt::teach_command_t::STOP, 17));
  ASSERT_EQ(peer_.replies.size(), 9u);
  EXPECT_EQ(peer_.replies[8].result, kitt::teach_reply_t::TAKEN);
  send(statusMsg(3000));
  EXPECT_EQ(peer_.ttc.back().mode, kitt::ttc_status_t::MODE_IDLE);
  EXPECT_EQ(peer_.ttc.back().last_command_sequence, 17);
}

// A (re)started controller asks for the primitives, and asks again when LEARNER_STATUS lists a
// version it does not have, at most once per second of robot time.
TEST_F(NodeTest, AsksForPrimitivesAtStartAndWhenTheLearnerHasNewerOnes) {
  {
    // memq delivers to the subscriptions of the time of publication: a node built now.
    Controller restarted(model_, defaultParams(7));
    const ControllerNode node(lcm_, restarted);
    drain();
    ASSERT_EQ(peer_.requests.size(), 1u);
    EXPECT_EQ(peer_.requests[0].requester, "controller");
    EXPECT_EQ(peer_.requests[0].reason, "start");
    EXPECT_EQ(peer_.requests[0].utime, 0);
  }
  peer_.requests.clear();
  kitt::learner_status_t learner{};
  kitt::learner_primitive_status_t ee{};
  ee.name = "ee";
  ee.version = 2;
  learner.primitives = {ee};
  learner.num_primitives = 1;
  auto learnerSays = [&] {
    lcm_.publish(channels::kLearnerStatus, &learner);
    drain();
  };
  send(statusMsg(1000));
  learnerSays();
  ASSERT_EQ(peer_.requests.size(), 1u);
  EXPECT_EQ(peer_.requests[0].reason, "LEARNER_STATUS lists ee v2");
  EXPECT_EQ(peer_.requests[0].utime, 1000);
  send(statusMsg(900'000));
  learnerSays();
  EXPECT_EQ(peer_.requests.size(), 1u);  // within a second of the last request
  send(statusMsg(1'100'000));
  learnerSays();
  EXPECT_EQ(peer_.requests.size(), 2u);
  // v2 received: up to date, no more requests.
  core::KinematicData data(model_);
  core::forwardKinematics(model_, data, status_.q);
  const core::Vector3 a = core::tipPose(model_, data).translation();
  const kitt::primitive_t p = testing::linePrimitive(a, a + core::Vector3(0.0, 0.01, 0.0), 0.5, "ee", 2);
  lcm_.publish(channels::kPrimitive, &p);
  send(statusMsg(3'000'000));
  learnerSays();
  EXPECT_EQ(peer_.requests.size(), 2u);
  // A version the controller rejected is not asked for again.
  kitt::primitive_t bad = testing::linePrimitive(a, a + core::Vector3(0.0, 0.01, 0.0), 0.5, "link_4", 1);
  bad.dim = 2;
  lcm_.publish(channels::kPrimitive, &bad);
  kitt::learner_primitive_status_t elbow{};
  elbow.name = "link_4";
  elbow.version = 1;
  learner.primitives = {ee, elbow};
  learner.num_primitives = 2;
  send(statusMsg(5'000'000));
  learnerSays();
  EXPECT_EQ(peer_.requests.size(), 2u);
  EXPECT_EQ(node_.stats().primitive_requests, 3);  // with its own start request
}

TEST_F(NodeTest, TakesPrimitivesAndExecutes) {
  send(statusMsg(1000));
  core::KinematicData data(model_);
  core::forwardKinematics(model_, data, status_.q);
  const core::Vector3 a = core::tipPose(model_, data).translation();
  const kitt::primitive_t p = testing::linePrimitive(a, a + core::Vector3(0.0, 0.01, 0.0), 0.5);
  lcm_.publish(channels::kPrimitive, &p);
  const kitt::teach_command_t c = testing::command(kitt::teach_command_t::EXECUTE, 7);
  lcm_.publish(channels::kTeachCommand, &c);
  drain();
  EXPECT_EQ(node_.stats().primitives_received, 1);
  send(statusMsg(2000));
  EXPECT_EQ(peer_.ttc.back().mode, kitt::ttc_status_t::MODE_EXECUTE);
  EXPECT_EQ(peer_.ttc.back().primitive, "ee");
  EXPECT_EQ(peer_.ttc.back().primitive_version, 1);
  EXPECT_EQ(peer_.ttc.back().last_command_sequence, 7);
}

// A primitive executed through a node on memq:// against a FakePlant, with a 20 N push on one
// body from 0.5 s to 1.5 s of the run (a correction): the set-up of the RT-contract tests below.
class CorrectedExecution {
 public:
  CorrectedExecution()
      : model_(core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7")),
        lcm_("memq://"),
        controller_(model_, defaultParams(7)),
        node_(lcm_, controller_),
        plant_(model_, startPosition()) {
    sendStatus();  // first status: the node's messages take their sizes
  }

  // Sends one status from the plant and handles everything on the bus; returns the allocations
  // of the handlers (the plant's status and its encoding are made before the counter starts)
  // and their wall time in @p ns.
  int64_t sendStatus(int64_t* ns = nullptr) {
    codec::encodeStatus(plant_.status(), msg_);
    bytes_.resize(static_cast<size_t>(msg_.getEncodedSize()));
    msg_.encode(bytes_.data(), 0, static_cast<int>(bytes_.size()));
    lcm_.publish(channels::kLwrStatus, bytes_.data(), static_cast<unsigned>(bytes_.size()));
    const auto t0 = std::chrono::steady_clock::now();
    const test::AllocationCounter counter;
    while (lcm_.handleTimeout(0) > 0) {
    }
    const int64_t allocations = counter.allocations();
    if (ns != nullptr) *ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                 std::chrono::steady_clock::now() - t0).count();
    plant_.apply(node_.lastOutput().command);
    return allocations;
  }

  // EXECUTE of a straight line of @p duration s (version @p version) from where the flange is.
  void execute(double duration, int version, int32_t sequence) {
    const core::Vector3 a = plant_.flange();
    kitt::primitive_t p =
        testing::linePrimitive(a, a + core::Vector3(0.05, 0.05, 0.0), duration);
    p.version = version;
    lcm_.publish(channels::kPrimitive, &p);
    const kitt::teach_command_t execute =
        testing::command(kitt::teach_command_t::EXECUTE, sequence);
    lcm_.publish(channels::kTeachCommand, &execute);
    while (lcm_.handleTimeout(0) > 0) {
    }
  }

  // One status of the run, with the push on @p body while 0.5 s <= t < 1.5 s.
  int64_t runStatus(int body, int64_t* ns = nullptr) {
    const double t = controller_.state().t_exec;
    plant_.push(t > 0.5 && t < 1.5 ? body : 0, core::Vector3(0.0, 20.0, 0.0));
    return sendStatus(ns);
  }

  static Eigen::VectorXd startPosition() {
    Eigen::VectorXd q0(7);
    q0 << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
    return q0;
  }

  core::KinematicModel model_;
  lcm::LCM lcm_;
  Controller controller_;
  ControllerNode node_;
  testing::FakePlant plant_;
  kitt::lwr_status_t msg_;
  std::vector<uint8_t> bytes_;
};

// The RT contract of the node (controller_node.hpp, item 6) for the whole status handler, not
// only the step: decoding LWR_STATUS into the preallocated message, the step, encoding and
// publishing LWR_COMMAND and TTC_STATUS, and at the end of the corrected run its DEMONSTRATION.
// A full execution (approach, run, a 20 N push on the flange that switches the stacks to
// [T_ic, T_ee] and back, the end of the run) goes through the handler; no status allocates,
// also the one that ends the corrected run and publishes the demonstration. No peer subscribes
// on this bus, so only the node's handler runs; the counter sees operator new (memq's own C
// queue uses malloc).
TEST(NodeAllocation, StatusHandlerAllocatesNothingOverACorrectedExecution) {
  CorrectedExecution rig;
  rig.execute(2.0, 1, 1);
  ASSERT_EQ(rig.controller_.mode(), Mode::kExecute);
  int handled = 0;
  int interaction_first = 0;
  int64_t max_ns = 0;
  int64_t demonstration_ns = 0;
  for (int k = 0; k < 6000 && rig.controller_.mode() == Mode::kExecute; ++k) {
    const int64_t demos_before = rig.node_.stats().demonstrations_published;
    const double t = rig.controller_.state().t_exec;
    int64_t ns = 0;
    const int64_t allocations = rig.runStatus(7, &ns);
    ++handled;
    max_ns = std::max(max_ns, ns);
    interaction_first += rig.node_.lastOutput().desired_stack == kStackIcEe ? 1 : 0;
    if (rig.node_.stats().demonstrations_published > demos_before) demonstration_ns = ns;
    ASSERT_EQ(allocations, 0) << "status " << k << " at t = " << t << " s allocated";
  }
  EXPECT_EQ(rig.controller_.mode(), Mode::kIdle);
  EXPECT_GT(handled, 2000);
  EXPECT_GT(interaction_first, 300);  // the push switched the stacks
  EXPECT_EQ(rig.node_.stats().demonstrations_published, 1);
  EXPECT_EQ(rig.node_.stats().commands_published, handled + 1);
  std::printf("status handler: max %.1f us, the status publishing the demonstration %.1f us\n",
              static_cast<double>(max_ns) * 1e-3, static_cast<double>(demonstration_ns) * 1e-3);
}

// The DEMONSTRATION of a corrected execution is the recorded measured configurations (state
// rec_q, one per record_period of the run) through forward kinematics, as the controller built
// it before it kept the points per step: the flange for a push on the flange (refines "ee" v1),
// the end of link_4 for a push on link_4 (teaches "link_4", base version 0). Compared bit for
// bit, with every other field.
TEST(NodeDemonstration, IsTheForwardKinematicsOfTheRecordedConfigurations) {
  struct Capture {
    void onDemonstration(const lcm::ReceiveBuffer*, const std::string&,
                         const kitt::demonstration_t* m) {
      list.push_back(*m);
    }
    std::vector<kitt::demonstration_t> list;
  } capture;
  CorrectedExecution rig;
  rig.lcm_.subscribe(channels::kDemonstration, &Capture::onDemonstration, &capture);
  const core::KinematicModel& model = rig.model_;
  const ControllerState& state = rig.controller_.state();
  core::KinematicData data(model);
  struct Case {
    int push_body;
    std::string primitive;
    int base_version;
  };
  const Case cases[] = {{7, "ee", 1}, {4, "link_4", 0}};
  int version = 0;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.primitive);
    capture.list.clear();
    ++version;
    rig.execute(2.0, version, version);
    ASSERT_EQ(rig.controller_.mode(), Mode::kExecute);
    int64_t end_utime = -1;
    for (int k = 0; k < 6000 && rig.controller_.mode() == Mode::kExecute; ++k) {
      end_utime = rig.plant_.status().utime;
      rig.runStatus(c.push_body);
    }
    ASSERT_EQ(capture.list.size(), 1u);
    const kitt::demonstration_t& d = capture.list[0];
    const bool ee = c.primitive == "ee";
    const int body = ee ? state.tasks.tip_body : model.findBody(c.primitive);
    const core::Vector3 p_BP = ee ? state.tasks.p_BT : model.bodyEndPoint(body);
    EXPECT_EQ(d.primitive, c.primitive);
    EXPECT_EQ(d.kind, kitt::demonstration_t::KIND_REFINEMENT);
    EXPECT_EQ(d.base_version, c.base_version);
    EXPECT_EQ(d.utime, end_utime);
    EXPECT_EQ(d.id, c.primitive + "-" + std::to_string(end_utime));
    EXPECT_EQ(d.source, "kitt-controller");
    EXPECT_GE(d.correction_start, 0.5);
    EXPECT_LT(d.correction_start, 0.6);
    EXPECT_EQ(d.sample_period, rig.controller_.params().record_period);
    const core::Vector3 in_link = ee ? core::Vector3::Zero() : p_BP;
    for (int i = 0; i < 3; ++i) EXPECT_EQ(d.point_in_link[i], in_link(i));
    ASSERT_EQ(d.num_dims, 3);
    ASSERT_EQ(d.num_samples, static_cast<int32_t>(state.rec_count));
    EXPECT_GT(d.num_samples, 150);
    for (size_t k = 0; k < state.rec_count; ++k) {
      core::forwardKinematics(model, data, state.rec_q[k]);
      const core::Vector3 p = core::pointPosition(data, body, p_BP);
      ASSERT_EQ(d.t[k], static_cast<double>(k) * d.sample_period) << "sample " << k;
      for (int i = 0; i < 3; ++i) ASSERT_EQ(d.position[k][static_cast<size_t>(i)], p(i)) << k;
    }
    // Back to idle where it ended, for the next case.
    for (int k = 0; k < 10; ++k) rig.sendStatus();
  }
}

}  // namespace
}  // namespace kitt::controller
