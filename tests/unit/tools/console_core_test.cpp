// kitt-console's core (tools/console/console_core.hpp): the inbox between the LCM thread and the
// streamer, the decimation, and the model that decodes, validates and encodes what the browser
// and GET /api/state get.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "console_core.hpp"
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
  ASSERT_EQ(ingest(model, "SIM_WORLD", encode(w), events), IngestResult::kState);
  EXPECT_EQ(model.world()["obstacles"][0]["kind"], "capsule");
  EXPECT_EQ(model.worldVersion(), 1);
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
