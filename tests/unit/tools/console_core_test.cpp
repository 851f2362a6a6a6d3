// kitt-console's core (tools/console/console_core.hpp): the inbox between the LCM thread and the
// streamer, the decimation, and the model that decodes, validates and encodes what the browser
// and GET /api/state get.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "console_core.hpp"
#include "operator_desk.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/learner_status_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/sim_world_t.hpp"
#include "kitt/ttc_status_t.hpp"

namespace {

using kitt::console::BusInbox;
using kitt::console::BusMessage;
using kitt::console::ConsoleModel;
using kitt::console::Decimator;
using kitt::console::IngestResult;
using nlohmann::json;

template <typename Msg>
std::vector<uint8_t> encode(const Msg& msg) {
  std::vector<uint8_t> buf(static_cast<size_t>(msg.getEncodedSize()));
  EXPECT_EQ(msg.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return buf;
}

kitt::lwr_status_t status(int64_t utime, int n, double q0) {
  kitt::lwr_status_t m;
  m.utime = utime;
  m.num_joints = n;
  for (auto* v : {&m.joint_position_measured, &m.joint_velocity_estimated,
                  &m.joint_position_commanded, &m.joint_position_ipo, &m.joint_torque_measured,
                  &m.joint_torque_commanded, &m.joint_torque_external}) {
    v->assign(static_cast<size_t>(n), 0.0);
  }
  for (int j = 0; j < n; ++j) m.joint_position_measured[static_cast<size_t>(j)] = q0 + 0.1 * j;
  return m;
}

std::vector<std::string> names7() {
  return {"joint_a1", "joint_a2", "joint_a3", "joint_a4", "joint_a5", "joint_a6", "joint_a7"};
}

IngestResult ingest(ConsoleModel& model, const std::string& channel,
                    const std::vector<uint8_t>& bytes, std::vector<json>& events) {
  return model.ingest(channel, bytes.data(), bytes.size(), events);
}

TEST(BusInbox, KeepsTheLatestStatePerChannelAndEveryEventInOrder) {
  BusInbox inbox(8);
  const uint8_t a[] = {1};
  const uint8_t b[] = {2, 2};
  const uint8_t c[] = {3};
  inbox.post("LWR_STATUS", a, sizeof(a));
  inbox.post("LWR_STATUS", b, sizeof(b));
  inbox.post("TEACH_COMMAND", a, sizeof(a));
  inbox.post("PRIMITIVE", c, sizeof(c));
  inbox.post("SOMETHING_ELSE", c, sizeof(c));
  std::vector<BusMessage> states;
  std::vector<BusMessage> events;
  inbox.drain(states, events);
  ASSERT_EQ(states.size(), 1u);
  EXPECT_EQ(states[0].channel, "LWR_STATUS");
  EXPECT_EQ(states[0].data, std::vector<uint8_t>({2, 2}));
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].channel, "TEACH_COMMAND");
  EXPECT_EQ(events[1].channel, "PRIMITIVE");
  const auto counters = inbox.counters();
  EXPECT_EQ(counters.state_messages, 2);
  EXPECT_EQ(counters.state_replaced, 1);
  EXPECT_EQ(counters.events, 2);
  EXPECT_EQ(counters.ignored, 1);
  // Nothing new: nothing drained (a state already drained is not sent again).
  inbox.drain(states, events);
  EXPECT_TRUE(states.empty());
  EXPECT_TRUE(events.empty());
}

TEST(BusInbox, AFullEventQueueDropsTheOldestAndCountsIt) {
  BusInbox inbox(3);
  for (uint8_t i = 0; i < 5; ++i) inbox.post("TEACH_COMMAND", &i, 1);
  std::vector<BusMessage> states;
  std::vector<BusMessage> events;
  inbox.drain(states, events);
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events.front().data[0], 2);
  EXPECT_EQ(events.back().data[0], 4);
  EXPECT_EQ(inbox.counters().events_dropped, 2);
  EXPECT_THROW({ const BusInbox none(0); }, std::invalid_argument);
}

TEST(Decimator, AtMostOneFramePerPeriodAndOnlyForANewState) {
  Decimator d(60.0);
  EXPECT_TRUE(d.due(10.0, 1));
  EXPECT_FALSE(d.due(10.001, 2));        // too soon
  EXPECT_TRUE(d.due(10.0 + 1.0 / 60.0, 2));
  EXPECT_FALSE(d.due(11.0, 2));          // nothing new
  EXPECT_TRUE(d.due(11.0, 3));
  EXPECT_THROW({ const Decimator zero(0.0); }, std::invalid_argument);
  EXPECT_THROW({ const Decimator nan(std::numeric_limits<double>::quiet_NaN()); },
               std::invalid_argument);
}

TEST(Decimator, KeepsTheRateWhenTheTicksAreNoMultipleOfThePeriod) {
  // The streamer ticks at about twice the frame rate: every 8 ms for 60 Hz frames (16.7 ms).
  // Frames must come at 60 per second, not every third tick (41.7 per second).
  Decimator d(60.0);
  int frames = 0;
  for (int k = 0; k < 1000; ++k) {  // 8 s
    if (d.due(100.0 + 0.008 * k, k)) ++frames;
  }
  EXPECT_GE(frames, 479);
  EXPECT_LE(frames, 481);
  // After a pause with nothing new the schedule restarts: no burst of frames to catch up.
  EXPECT_TRUE(d.due(200.0, 5000));
  EXPECT_FALSE(d.due(200.008, 5001));
  EXPECT_TRUE(d.due(200.0168, 5002));
}

TEST(ConsoleModel, StateHasTheUtimeAndJointsOfTheLatestStatus) {
  ConsoleModel model(names7(), "/robot/lwr4plus.urdf");
  std::vector<json> events;
  EXPECT_EQ(model.state()["utime"], -1);
  EXPECT_TRUE(model.state()["joint_position"].empty());
  ASSERT_EQ(ingest(model, "LWR_STATUS", encode(status(1000, 7, 0.5)), events), IngestResult::kState);
  ASSERT_EQ(ingest(model, "LWR_STATUS", encode(status(2000, 7, -0.25)), events), IngestResult::kState);
  const json s = model.state();
  EXPECT_EQ(s["utime"], 2000);
  ASSERT_EQ(s["joint_position"].size(), 7u);
  for (size_t j = 0; j < 7; ++j) {
    EXPECT_DOUBLE_EQ(s["joint_position"][j].get<double>(), -0.25 + 0.1 * static_cast<double>(j));
  }
  EXPECT_EQ(s["joint_names"][6], "joint_a7");
  EXPECT_EQ(model.utime(), 2000);
  EXPECT_TRUE(events.empty());
  // The state survives a JSON round trip (what GET /api/state sends).
  EXPECT_EQ(json::parse(s.dump())["utime"], 2000);
}

TEST(ConsoleModel, BadStatusesAreRejectedCountedAndChangeNothing) {
  ConsoleModel model(names7(), "/robot/x.urdf");
  std::vector<json> events;
  ASSERT_EQ(ingest(model, "LWR_STATUS", encode(status(1000, 7, 0.5)), events), IngestResult::kState);
  const int64_t version = model.stateVersion();
  // Wrong joint count, NaN, a negative utime, bytes that are no lwr_status_t, a cut message.
  kitt::lwr_status_t nan = status(3000, 7, 0.0);
  nan.joint_position_measured[3] = std::numeric_limits<double>::quiet_NaN();
  const std::vector<uint8_t> garbage = {1, 2, 3, 4, 5, 6, 7, 8, 9};
  std::vector<uint8_t> cut = encode(status(4000, 7, 0.0));
  cut.resize(cut.size() - 5);
  EXPECT_EQ(ingest(model, "LWR_STATUS", encode(status(2000, 6, 0.0)), events), IngestResult::kRejected);
  EXPECT_EQ(ingest(model, "LWR_STATUS", encode(nan), events), IngestResult::kRejected);
  EXPECT_EQ(ingest(model, "LWR_STATUS", encode(status(-1, 7, 0.0)), events), IngestResult::kRejected);
  EXPECT_EQ(ingest(model, "LWR_STATUS", garbage, events), IngestResult::kRejected);
  EXPECT_EQ(ingest(model, "LWR_STATUS", cut, events), IngestResult::kRejected);
  EXPECT_EQ(ingest(model, "TTC_STATUS", garbage, events), IngestResult::kRejected);
  EXPECT_EQ(ingest(model, "PRIMITIVE", garbage, events), IngestResult::kRejected);
  EXPECT_EQ(ingest(model, "NOT_A_KITT_CHANNEL", garbage, events), IngestResult::kIgnored);
  EXPECT_EQ(model.state()["utime"], 1000);
  EXPECT_EQ(model.stateVersion(), version);
  EXPECT_EQ(model.rejectedByChannel().at("LWR_STATUS"), 5);
  EXPECT_EQ(model.rejectedByChannel().at("TTC_STATUS"), 1);
  EXPECT_EQ(model.state()["counters"]["rejected"]["PRIMITIVE"], 1);
  EXPECT_TRUE(events.empty());
}

TEST(ConsoleModel, ControllerStateGivesModeWeightsAndContact) {
  ConsoleModel model(names7(), "/robot/x.urdf");
  std::vector<json> events;
  kitt::ttc_status_t t{};
  t.utime = 5000;
  t.mode = kitt::ttc_status_t::MODE_EXECUTE;
  t.num_stacks = 3;
  t.stack_names = {"[Tee]", "[Tee,Tic]", "[Tic,Tee]"};
  t.weights = {0.2, 0.5, 0.3};
  t.force_external[2] = -12.0;
  t.force_norm = 12.0;
  t.contact_link = "link_4";
  t.primitive = "ee";
  t.primitive_version = 2;
  ASSERT_EQ(ingest(model, "TTC_STATUS", encode(t), events), IngestResult::kState);
  json s = model.state();
  EXPECT_EQ(s["mode"], "EXECUTE");
  EXPECT_EQ(s["weights"], json({0.2, 0.5, 0.3}));
  EXPECT_EQ(s["stack_names"][1], "[Tee,Tic]");
  EXPECT_EQ(s["controller"]["contact_link"], "link_4");
  EXPECT_EQ(s["controller"]["force_external"][2], -12.0);
  // A non-finite weight is rejected: the last good controller state stays.
  t.weights[1] = std::numeric_limits<double>::infinity();
  t.mode = kitt::ttc_status_t::MODE_FAULT;
  EXPECT_EQ(ingest(model, "TTC_STATUS", encode(t), events), IngestResult::kRejected);
  EXPECT_EQ(model.state()["mode"], "EXECUTE");
  EXPECT_EQ(kitt::console::modeName(42), "UNKNOWN(42)");
}

kitt::primitive_t primitive(const std::string& name, int version, int samples) {
  kitt::primitive_t p{};
  p.name = name;
  p.version = version;
  p.dim = 3;
  p.num_samples = samples;
  p.generation_method = "phase-gmr";
  for (int i = 0; i < samples; ++i) {
    p.position.push_back({0.001 * i, 0.0, 0.5});
    p.velocity.push_back({0.0, 0.0, 0.0});
  }
  return p;
}

TEST(ConsoleModel, PrimitivesAreEventsWithASubsampledPathAndTheNewestVersionsKept) {
  kitt::console::ModelLimits limits;
  limits.max_path_points = 50;
  limits.versions_per_primitive = 2;
  ConsoleModel model(names7(), "/robot/x.urdf", limits);
  std::vector<json> events;
  for (int v = 1; v <= 3; ++v) {
    ASSERT_EQ(ingest(model, "PRIMITIVE", encode(primitive("ee", v, 1001)), events), IngestResult::kEvent);
  }
  ASSERT_EQ(events.size(), 3u);
  const json& ev = events.back();
  EXPECT_EQ(ev["type"], "event");
  EXPECT_EQ(ev["channel"], "PRIMITIVE");
  EXPECT_EQ(ev["version"], 3);
  ASSERT_EQ(ev["path"].size(), 50u);
  EXPECT_DOUBLE_EQ(ev["path"][0][0].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(ev["path"][49][0].get<double>(), 1.0);  // the last sample kept
  const json hello = model.hello();
  EXPECT_EQ(hello["type"], "hello");
  EXPECT_EQ(hello["robot"]["urdf"], "/robot/x.urdf");
  ASSERT_EQ(hello["primitives"]["ee"].size(), 2u);
  EXPECT_EQ(hello["primitives"]["ee"][0]["version"], 2);
  EXPECT_EQ(hello["events"].size(), 3u);
  // A path with a NaN is rejected.
  kitt::primitive_t bad = primitive("ee", 4, 10);
  bad.position[5][1] = std::nan("");
  EXPECT_EQ(ingest(model, "PRIMITIVE", encode(bad), events), IngestResult::kRejected);
  EXPECT_EQ(events.size(), 3u);
}

TEST(ConsoleModel, LearnerReportsUpdateTheStateOnlyNamedEventsAreKept) {
  ConsoleModel model(names7(), "/robot/x.urdf");
  std::vector<json> events;
  kitt::learner_status_t l{};
  l.utime = 10;
  l.event = "";
  ASSERT_EQ(ingest(model, "LEARNER_STATUS", encode(l), events), IngestResult::kEvent);
  l.event = "fit ee v1";
  ASSERT_EQ(ingest(model, "LEARNER_STATUS", encode(l), events), IngestResult::kEvent);
  EXPECT_EQ(events.size(), 2u);  // both go to the browser (its learner panel)
  const json hello = model.hello();
  ASSERT_EQ(hello["events"].size(), 1u);  // a late browser gets the named event only
  EXPECT_EQ(hello["events"][0]["event"], "fit ee v1");
  EXPECT_EQ(model.state()["learner"]["event"], "fit ee v1");
}

TEST(ConsoleModel, WorldWithInconsistentDistancesIsRejected) {
  ConsoleModel model(names7(), "/robot/x.urdf");
  std::vector<json> events;
  EXPECT_TRUE(model.world().is_null());
  kitt::sim_world_t w{};
  w.utime = 7;
  w.num_obstacles = 1;
  kitt::sim_obstacle_t o{};
  o.name = "table";
  o.kind = kitt::sim_obstacle_t::KIND_CAPSULE;
  o.p1[0] = 1.0;
  o.radius = 0.05;
  w.obstacles = {o};
  w.num_links = 2;
  w.link_names = {"link_1", "link_2"};
  w.num_distances = 2;
  w.link_obstacle_distance = {0.3, 0.2};
  w.gripper_closed = true;
  w.part_present = true;
  w.part_held = true;
  w.part_position[2] = 0.05;
  w.parts_placed = 2;
  w.last_placed[0] = -0.6;
  ASSERT_EQ(ingest(model, "SIM_WORLD", encode(w), events), IngestResult::kState);
  EXPECT_EQ(model.world()["obstacles"][0]["kind"], "capsule");
  EXPECT_EQ(model.world()["gripper"]["part_held"], true);
  EXPECT_EQ(model.world()["gripper"]["part_position"][2], 0.05);
  EXPECT_EQ(model.world()["gripper"]["parts_placed"], 2);
  EXPECT_EQ(model.world()["gripper"]["last_placed"][0], -0.6);
  EXPECT_EQ(model.worldVersion(), 1);
  w.part_position[1] = std::nan("");
  EXPECT_EQ(ingest(model, "SIM_WORLD", encode(w), events), IngestResult::kRejected);
  w.part_position[1] = 0.0;
  w.num_distances = 1;
  w.link_obstacle_distance = {0.3};
  EXPECT_EQ(ingest(model, "SIM_WORLD", encode(w), events), IngestResult::kRejected);
  w.num_distances = 2;
  w.link_obstacle_distance = {0.3, 0.2};
  w.obstacles[0].radius = -1.0;
  EXPECT_EQ(ingest(model, "SIM_WORLD", encode(w), events), IngestResult::kRejected);
  EXPECT_EQ(model.worldVersion(), 1);
}

TEST(PathJson, SubsamplesEvenlyAndPadsMissingDimensions) {
  std::vector<std::vector<double>> p;
  for (int i = 0; i < 10; ++i) p.push_back({double(i), 1.0});
  const json j = kitt::console::pathJson(p, 4);
  ASSERT_EQ(j.size(), 4u);
  EXPECT_EQ(j[0], json({0.0, 1.0, 0.0}));
  EXPECT_EQ(j[1][0], 3.0);
  EXPECT_EQ(j[3][0], 9.0);
  EXPECT_EQ(kitt::console::pathJson(p, 100).size(), 10u);
  EXPECT_TRUE(kitt::console::pathJson({}, 10).empty());
}

}  // namespace

// --- the operator panel (operator_desk.hpp) ---------------------------------------------------

namespace {

using kitt::console::OperatorDesk;

kitt::teach_reply_t answer(const kitt::teach_command_t& c, const std::string& receiver,
                           int8_t result, const std::string& reason) {
  kitt::teach_reply_t r;
  r.sequence = c.sequence;
  r.command = c.command;
  r.receiver = receiver;
  r.result = result;
  r.reason = reason;
  r.num_params = 0;
  return r;
}

json request(const std::string& id, const std::string& words) {
  return {{"id", id}, {"command", words}};
}

}  // namespace

TEST(OperatorDesk, ACommandIsResentUntilItsReceiverAnswersThenTaken) {
  OperatorDesk desk(100, {2.0, 0.2, 32});
  const json sent = desk.submit(request("a-1", "STOP"), 10.0);
  EXPECT_EQ(sent["status"], "sent");
  EXPECT_EQ(sent["sequence"], 100);
  std::vector<kitt::teach_command_t> out;
  EXPECT_TRUE(desk.poll(10.0, 777, out).empty());
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].command, kitt::teach_command_t::STOP);
  EXPECT_EQ(out[0].sequence, 100);
  EXPECT_EQ(out[0].utime, 777);
  desk.poll(10.1, 778, out);
  EXPECT_EQ(out.size(), 1u);  // not yet due
  desk.poll(10.25, 779, out);
  ASSERT_EQ(out.size(), 2u);  // resent: the same message
  EXPECT_EQ(out[1].sequence, 100);
  EXPECT_EQ(out[1].utime, 777);
  // A reply to another sequence or command is not this command's.
  kitt::teach_reply_t other = answer(out[0], "controller", kitt::teach_reply_t::TAKEN, "");
  other.sequence = 99;
  desk.onReply(other);
  EXPECT_TRUE(desk.poll(10.3, 780, out).empty());
  desk.onReply(answer(out[0], "controller", kitt::teach_reply_t::TAKEN, "holding"));
  const auto done = desk.poll(10.31, 780, out);
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0]["id"], "a-1");
  EXPECT_EQ(done[0]["status"], "taken");
  EXPECT_EQ(done[0]["replies"][0]["result"], "TAKEN");
  EXPECT_EQ(done[0]["replies"][0]["reason"], "holding");
  EXPECT_EQ(done[0]["sends"], 2);
  EXPECT_EQ(desk.pending(), 0u);
  EXPECT_EQ(desk.published(), 2);
}

TEST(OperatorDesk, ARefusalCarriesItsReasonAndSilenceIsNoReply) {
  OperatorDesk desk(1, {1.0, 0.2, 32});
  desk.submit(request("r", "execute nope"), 0.0);
  desk.submit(request("s", "fit ee"), 0.0);
  std::vector<kitt::teach_command_t> out;
  desk.poll(0.0, 0, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].command, kitt::teach_command_t::EXECUTE);
  EXPECT_EQ(out[0].primitive, "nope");
  EXPECT_EQ(out[1].command, kitt::teach_command_t::FIT);
  desk.onReply(answer(out[0], "controller", kitt::teach_reply_t::REFUSED, "unknown primitive 'nope'"));
  auto done = desk.poll(0.5, 0, out);
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0]["status"], "refused");
  EXPECT_NE(done[0]["message"].get<std::string>().find("unknown primitive 'nope'"), std::string::npos);
  // FIT is the learner's: a controller reply does not complete it; the timeout does.
  desk.onReply(answer(out[1], "controller", kitt::teach_reply_t::TAKEN, ""));
  EXPECT_TRUE(desk.poll(0.99, 0, out).empty());
  done = desk.poll(1.0, 0, out);
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0]["status"], "no_reply");
  EXPECT_NE(done[0]["message"].get<std::string>().find("no reply from learner"), std::string::npos);
}

TEST(OperatorDesk, BadWordsAndParametersOutOfTheirLimitsAreNotSent) {
  OperatorDesk desk(1);
  const auto why = [&](const std::string& words) {
    const json r = desk.submit(request("x", words), 0.0);
    EXPECT_EQ(r["status"], "invalid") << words;
    return r["message"].get<std::string>();
  };
  EXPECT_EQ(why("fly"), "unknown command 'fly'");
  EXPECT_EQ(why("record ee"), "usage: record start NAME | record stop NAME");
  EXPECT_EQ(why("status"), "'status' is a query of kitt-teach, not a command");
  EXPECT_EQ(why("set fi=-1"), "fi = -1: expected a finite value >= 0 N; not sent");
  EXPECT_EQ(why("set eta=2"), "eta = 2: expected 0..1; not sent");
  EXPECT_EQ(why("set fi=10 fs=5"), "fs = 5 is below fi = 10: expected fs >= fi; not sent");
  EXPECT_EQ(why("set c=nan"), "c = nan: expected a finite value >= 0 m/(N s); not sent");
  EXPECT_EQ(desk.invalid(), 7);
  std::vector<kitt::teach_command_t> out;
  desk.poll(0.0, 0, out);
  EXPECT_TRUE(out.empty());
  // Within the limits: sent to both receivers.
  EXPECT_EQ(desk.submit(request("y", "set fi=4 fs=20 c=0.01 eta=0.5"), 0.0)["status"], "sent");
  desk.poll(0.0, 0, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].command, kitt::teach_command_t::SET_PARAMS);
  EXPECT_EQ(out[0].param_names, (std::vector<std::string>{"fi", "fs", "c", "eta"}));
}

TEST(OperatorDesk, TheHelloCarriesTheParameterTable) {
  ConsoleModel model({"j1"}, "/robot/x.urdf");
  const json params = model.hello()["operator_params"];
  ASSERT_EQ(params.size(), 4u);
  EXPECT_EQ(params[0]["name"], "fi");
  EXPECT_TRUE(params[0]["max"].is_null());
  EXPECT_EQ(params[3]["name"], "eta");
  EXPECT_EQ(params[3]["max"], 1.0);
}
