// `kitt-teach run SCRIPT`: the parser (every step kind; every bad line reported with its number,
// nothing kept of a bad line), the wait conditions on a bus snapshot, and whole scripts run on
// memq:// against a fake controller and learner (replies, TTC_STATUS, PRIMITIVE) and a fake
// driver clock (each LWR_STATUS handled publishes the next, 1 ms later): a session that ends
// with exit 0, a refusal (exit 3) and a wait that times out (exit 4), each naming its line and
// followed by a STOP.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "kitt/core/channels.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/teach_reply_t.hpp"
#include "kitt/ttc_status_t.hpp"
#include "script.hpp"
#include "teach_node.hpp"

namespace kitt::teach {
namespace {

using T = kitt::teach_command_t;
using K = ScriptStep::Kind;

TEST(TeachScriptParse, EveryStepKindWithItsLine) {
  const Script s = parseScript(
      "# a session\n"
      "\n"
      "teach            # the arm follows the hand\n"
      "record start ee\n"
      "wait time 2.5\n"
      "record stop ee\n"
      "fit ee\n"
      "wait primitive ee v1 timeout 30\n"
      "execute ee\n"
      "wait mode EXECUTE\n"
      "wait rest timeout 20\n"
      "  stop  \n",
      2.0);
  ASSERT_TRUE(s.errors.empty()) << s.errors[0];
  ASSERT_EQ(s.steps.size(), 10u);
  EXPECT_EQ(s.steps[0].kind, K::kCommand);
  EXPECT_EQ(s.steps[0].line, 3);
  EXPECT_EQ(s.steps[0].text, "teach");
  EXPECT_EQ(s.steps[0].request.command, T::TEACH);
  EXPECT_EQ(s.steps[1].request.command, T::RECORD_START);
  EXPECT_EQ(s.steps[1].request.primitive, "ee");
  EXPECT_EQ(s.steps[2].kind, K::kWaitTime);
  EXPECT_EQ(s.steps[2].duration_s, 2.5);
  EXPECT_EQ(s.steps[2].timeout_s, 4.5);  // the robot time plus the default
  EXPECT_EQ(s.steps[4].request.command, T::FIT);
  EXPECT_EQ(s.steps[5].kind, K::kWaitPrimitive);
  EXPECT_EQ(s.steps[5].line, 8);
  EXPECT_EQ(s.steps[5].name, "ee");
  EXPECT_EQ(s.steps[5].version, 1);
  EXPECT_EQ(s.steps[5].timeout_s, 30.0);
  EXPECT_EQ(s.steps[7].kind, K::kWaitMode);
  EXPECT_EQ(s.steps[7].mode, kitt::ttc_status_t::MODE_EXECUTE);
  EXPECT_EQ(s.steps[7].timeout_s, 2.0);
  EXPECT_EQ(s.steps[8].kind, K::kWaitRest);
  EXPECT_EQ(s.steps[8].timeout_s, 20.0);
  EXPECT_EQ(s.steps[9].request.command, T::STOP);
  EXPECT_EQ(s.steps[9].line, 12);
  EXPECT_EQ(s.steps[9].text, "stop");
}

TEST(TeachScriptParse, BadLinesAreRejectedWithTheirNumbers) {
  const Script s = parseScript(
      "teach\n"                          // 1 good
      "bogus words\n"                    // 2
      "record start\n"                   // 3
      "wait primitive ee 1\n"            // 4
      "wait mode DANCING\n"              // 5
      "wait time -1\n"                   // 6
      "wait rest timeout\n"              // 7
      "wait rest timeout 0\n"            // 8
      "wait\n"                           // 9
      "session\n"                        // 10
      "set fi=abc\n"                     // 11
      "# wait forever\n"                 // 12 comment
      "stop\n",                          // 13 good
      2.0);
  ASSERT_EQ(s.steps.size(), 2u);
  EXPECT_EQ(s.steps[0].line, 1);
  EXPECT_EQ(s.steps[1].line, 13);
  const std::vector<std::string> expected = {
      "line 2: `bogus words`: unknown command 'bogus'",
      "line 3: `record start`: usage: record start NAME | record stop NAME",
      "line 4: `wait primitive ee 1`: version '1': expected v1, v2, ...",
      "line 5: `wait mode DANCING`: mode 'DANCING': expected one of IDLE, TEACH, WAIT_GRASP, "
      "WAIT_RELEASE, EXECUTE, HOME, IMPEDANCE, FAULT, HELD",
      "line 6: `wait time -1`: time '-1': expected seconds of robot time > 0",
      "line 7: `wait rest timeout`: usage: wait rest [timeout S]",
      "line 8: `wait rest timeout 0`: timeout '0': expected seconds, 0 < timeout <= 86400",
      "line 9: `wait`: unknown wait '' (primitive, mode, rest or time)",
      "line 10: `session`: 'session' is not a script step",
  };
  ASSERT_EQ(s.errors.size(), expected.size() + 1) << s.errors.back();
  for (size_t k = 0; k < expected.size(); ++k) EXPECT_EQ(s.errors[k], expected[k]);
  EXPECT_EQ(s.errors.back().rfind("line 11: `set fi=abc`: ", 0), 0u) << s.errors.back();
}

ScriptStep step(const std::string& line) {
  const Script s = parseScript(line, 2.0);
  EXPECT_TRUE(s.errors.empty()) << s.errors[0];
  return s.steps.empty() ? ScriptStep{} : s.steps[0];
}

TEST(TeachScriptWait, ConditionsOnTheBus) {
  BusSnapshot bus;
  WaitProgress none;
  // A primitive: by its PRIMITIVE message or by LEARNER_STATUS, this version or newer.
  const ScriptStep v2 = step("wait primitive ee v2");
  EXPECT_FALSE(waitDone(v2, bus, none));
  kitt::primitive_t p;
  p.name = "ee";
  p.version = 1;
  bus.primitives.push_back(p);
  EXPECT_FALSE(waitDone(v2, bus, none));
  kitt::learner_status_t learner{};
  kitt::learner_primitive_status_t ee{};
  ee.name = "ee";
  ee.version = 3;
  learner.primitives = {ee};
  learner.num_primitives = 1;
  bus.learner = learner;
  EXPECT_TRUE(waitDone(v2, bus, none));
  EXPECT_FALSE(waitDone(step("wait primitive link_4 v1"), bus, none));
  // A mode.
  const ScriptStep execute = step("wait mode EXECUTE");
  EXPECT_FALSE(waitDone(execute, bus, none));
  kitt::ttc_status_t ttc{};
  ttc.mode = kitt::ttc_status_t::MODE_TEACH;
  bus.controller = ttc;
  EXPECT_FALSE(waitDone(execute, bus, none));
  bus.controller->mode = kitt::ttc_status_t::MODE_EXECUTE;
  EXPECT_TRUE(waitDone(execute, bus, none));
  // Rest: every speed below kRestSpeed for kRestTime of robot time; a motion restarts it.
  const ScriptStep rest = step("wait rest");
  WaitProgress progress;
  EXPECT_FALSE(waitDone(rest, bus, progress));  // no status yet
  bus.statuses = 1;
  bus.status_utime = 1'000'000;
  bus.joint_speed = 0.5 * kRestSpeed;
  EXPECT_FALSE(waitDone(rest, bus, progress));
  bus.status_utime = 1'150'000;
  EXPECT_FALSE(waitDone(rest, bus, progress));
  bus.joint_speed = 2.0 * kRestSpeed;
  bus.status_utime = 1'190'000;
  EXPECT_FALSE(waitDone(rest, bus, progress));
  bus.joint_speed = 0.0;
  bus.status_utime = 1'200'000;
  EXPECT_FALSE(waitDone(rest, bus, progress));
  bus.status_utime = 1'399'000;
  EXPECT_FALSE(waitDone(rest, bus, progress));
  bus.status_utime = 1'400'000;
  EXPECT_TRUE(waitDone(rest, bus, progress));
  // Robot time, from the first status seen while waiting.
  const ScriptStep time = step("wait time 0.5");
  WaitProgress clock;
  EXPECT_FALSE(waitDone(time, bus, clock));
  bus.status_utime = 1'899'000;
  EXPECT_FALSE(waitDone(time, bus, clock));
  bus.status_utime = 1'900'000;
  EXPECT_TRUE(waitDone(time, bus, clock));
}

// A fake kitt on memq: replies to every command (the learner's FIT and RESET as "learner", the
// rest as "controller", refusing EXECUTE of anything but ee), the controller's mode in a
// TTC_STATUS with every status, PRIMITIVE ee v1 after FIT, and a driver clock: each LWR_STATUS
// handled publishes the next one 1 ms later (until 60 s of robot time), moving until 0.5 s
// after the last command and at rest after.
struct FakeKitt {
  lcm::LCM* lcm = nullptr;
  int8_t mode = kitt::ttc_status_t::MODE_IDLE;
  int64_t utime = 0;
  int64_t moving_until = 500'000;
  std::vector<int8_t> commands;

  void onCommand(const lcm::ReceiveBuffer*, const std::string&, const kitt::teach_command_t* c) {
    commands.push_back(c->command);
    kitt::teach_reply_t r{};
    r.num_params = 0;
    r.sequence = c->sequence;
    r.command = c->command;
    const bool learner = c->command == T::FIT || c->command == T::RESET;
    r.receiver = learner ? "learner" : "controller";
    r.result = kitt::teach_reply_t::TAKEN;
    if (c->command == T::EXECUTE && c->primitive != "ee") {
      r.result = kitt::teach_reply_t::REFUSED;
      r.reason = "unknown primitive '" + c->primitive + "'";
    } else if (c->command == T::TEACH) {
      mode = kitt::ttc_status_t::MODE_TEACH;
    } else if (c->command == T::EXECUTE) {
      mode = kitt::ttc_status_t::MODE_EXECUTE;
    } else if (c->command == T::STOP) {
      mode = kitt::ttc_status_t::MODE_IDLE;
    }
    moving_until = utime + 500'000;
    lcm->publish(channels::kTeachReply, &r);
    if (c->command == T::FIT) {
      kitt::primitive_t p{};
      p.name = "ee";
      p.version = 1;
      lcm->publish(channels::kPrimitive, &p);
    }
  }
  void onStatus(const lcm::ReceiveBuffer*, const std::string&, const kitt::lwr_status_t* s) {
    utime = s->utime;
    kitt::ttc_status_t ttc{};
    ttc.utime = utime;
    ttc.mode = mode;
    ttc.num_stacks = 0;
    lcm->publish(channels::kTtcStatus, &ttc);
    if (utime < 60'000'000) publishStatus(utime + 1000);
  }
  void publishStatus(int64_t t) {
    kitt::lwr_status_t s{};
    s.utime = t;
    s.num_joints = 7;
    const double speed = t < moving_until ? 0.2 : 0.001;
    s.joint_position_measured.assign(7, 0.0);
    s.joint_velocity_estimated.assign(7, speed);
    s.joint_position_commanded.assign(7, 0.0);
    s.joint_position_ipo.assign(7, 0.0);
    s.joint_torque_measured.assign(7, 0.0);
    s.joint_torque_commanded.assign(7, 0.0);
    s.joint_torque_external.assign(7, 0.0);
    lcm->publish(channels::kLwrStatus, &s);
  }
};

struct ScriptRun {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::string readAll(std::FILE* f) {
  std::rewind(f);
  std::string s;
  char buf[512];
  for (size_t n; (n = std::fread(buf, 1, sizeof(buf), f)) > 0;) s.append(buf, n);
  std::fclose(f);
  return s;
}

ScriptRun runOnFakeKitt(const std::string& text, FakeKitt& kitt) {
  lcm::LCM lcm("memq://");
  EXPECT_TRUE(lcm.good());
  kitt.lcm = &lcm;
  TeachNode node(lcm);
  lcm.subscribe(channels::kTeachCommand, &FakeKitt::onCommand, &kitt);
  lcm.subscribe(channels::kLwrStatus, &FakeKitt::onStatus, &kitt);
  kitt.publishStatus(1000);
  const Script script = parseScript(text, 5.0);
  EXPECT_TRUE(script.errors.empty());
  std::FILE* out = std::tmpfile();
  std::FILE* err = std::tmpfile();
  ScriptRun r;
  r.exit_code = runScript(node, script, "session.kitt", 5.0, out, err);
  r.out = readAll(out);
  r.err = readAll(err);
  return r;
}

TEST(TeachScriptRun, ASessionRunsToTheEnd) {
  FakeKitt kitt;
  const ScriptRun r = runOnFakeKitt(
      "teach\n"
      "wait mode TEACH\n"
      "record start ee\n"
      "wait time 1.0\n"
      "record stop ee\n"
      "fit ee\n"
      "wait primitive ee v1\n"
      "execute ee\n"
      "wait mode EXECUTE\n"
      "wait rest\n"
      "stop\n"
      "wait mode IDLE\n",
      kitt);
  EXPECT_EQ(r.exit_code, kExitTaken) << r.out << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(kitt.commands, (std::vector<int8_t>{T::TEACH, T::RECORD_START, T::RECORD_STOP, T::FIT,
                                                T::EXECUTE, T::STOP}));
  EXPECT_NE(r.out.find("session.kitt:7: wait primitive ee v1\n  done\n"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("session.kitt:11: stop\ncontroller took STOP"), std::string::npos) << r.out;
  // `wait time 1.0` let 1 s of robot time pass; `wait rest` waited for the motion to end.
  EXPECT_GE(kitt.utime, 1'000 + 1'000'000 + 500'000);
}

TEST(TeachScriptRun, TheFailingStepEndsTheRunNamingItsLine) {
  FakeKitt refused_kitt;
  const ScriptRun refused = runOnFakeKitt("teach\n\nexecute no_such_primitive\nstop\n",
                                          refused_kitt);
  EXPECT_EQ(refused.exit_code, kExitRefused);
  EXPECT_EQ(refused.err,
            "session.kitt:3: execute no_such_primitive: failed (exit 3): controller refused "
            "EXECUTE: unknown primitive 'no_such_primitive'\n"
            "session.kitt: STOP after the failure: taken\n");
  // Not the script's own `stop` of line 4: the STOP after the failure.
  EXPECT_EQ(refused_kitt.commands, (std::vector<int8_t>{T::TEACH, T::EXECUTE, T::STOP}));
  EXPECT_EQ(refused.out.find("session.kitt:4"), std::string::npos) << refused.out;
  FakeKitt waiting_kitt;
  const ScriptRun waited =
      runOnFakeKitt("teach\nwait primitive ee v1 timeout 0.3\nstop\n", waiting_kitt);
  EXPECT_EQ(waited.exit_code, kExitNoReply);
  EXPECT_EQ(waited.err,
            "session.kitt:2: wait primitive ee v1 timeout 0.3: failed (exit 4): ee v1 not "
            "published within 0.3 s\n"
            "session.kitt: STOP after the failure: taken\n");
  EXPECT_EQ(waiting_kitt.mode, kitt::ttc_status_t::MODE_IDLE);  // stopped
}

}  // namespace
}  // namespace kitt::teach
