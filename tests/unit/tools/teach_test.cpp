// kitt-teach's core (words -> request, replies -> exit code) and its node on memq:// against a
// receiver that answers only the third copy of a command (resends until the reply, then stops),
// and against no receiver (exit 4 when the deadline passes).

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <string>
#include <vector>

#include "kitt/core/channels.hpp"
#include "kitt/teach_command_t.hpp"
#include "session.hpp"
#include "teach.hpp"
#include "teach_node.hpp"

namespace kitt::teach {
namespace {

using T = kitt::teach_command_t;
using R = kitt::teach_reply_t;

Request parse(const std::vector<std::string>& words) {
  const Parsed p = parseCommand(words);
  EXPECT_TRUE(p.request.has_value()) << p.error;
  return p.request.value_or(Request{});
}

R reply(const std::string& receiver, int8_t result, const std::string& reason = "",
        std::vector<std::string> params = {}) {
  R r;
  r.sequence = 5;
  r.command = T::SET_PARAMS;
  r.receiver = receiver;
  r.result = result;
  r.reason = reason;
  r.num_params = static_cast<int32_t>(params.size());
  r.params = std::move(params);
  return r;
}

TEST(TeachParse, WordsBecomeCommandsForTheirReceivers) {
  const Request exec = parse({"execute", "ee", "impedance=1"});
  EXPECT_EQ(exec.kind, Request::Kind::kCommand);
  EXPECT_EQ(exec.command, T::EXECUTE);
  EXPECT_EQ(exec.primitive, "ee");
  ASSERT_EQ(exec.params.size(), 1u);
  EXPECT_EQ(exec.params[0].first, "impedance");
  EXPECT_EQ(exec.params[0].second, 1.0);
  EXPECT_EQ(exec.receivers, std::vector<std::string>{"controller"});
  EXPECT_EQ(parse({"record", "start", "link_4"}).command, T::RECORD_START);
  EXPECT_EQ(parse({"record", "stop", "ee"}).command, T::RECORD_STOP);
  EXPECT_EQ(parse({"stop"}).command, T::STOP);
  EXPECT_EQ(parse({"home"}).command, T::HOME);
  EXPECT_EQ(parse({"teach"}).command, T::TEACH);
  const Request fit = parse({"fit", "ee"});
  EXPECT_EQ(fit.command, T::FIT);
  EXPECT_EQ(fit.receivers, std::vector<std::string>{"learner"});
  EXPECT_EQ(parse({"reset", "link_4"}).command, T::RESET);
  const Request set = parse({"set", "fi=6", "eta=0.25"});
  EXPECT_EQ(set.command, T::SET_PARAMS);
  EXPECT_EQ(set.receivers, (std::vector<std::string>{"controller", "learner"}));
  ASSERT_EQ(set.params.size(), 2u);
  EXPECT_EQ(set.params[1].second, 0.25);
  EXPECT_EQ(parse({"status"}).kind, Request::Kind::kStatus);
  EXPECT_EQ(parse({"primitives"}).kind, Request::Kind::kPrimitives);
}

TEST(TeachParse, BadWordsAreUsageErrorsThatSayWhy) {
  const auto error = [](const std::vector<std::string>& words) {
    const Parsed p = parseCommand(words);
    EXPECT_FALSE(p.request.has_value());
    return p.error;
  };
  EXPECT_EQ(error({}), "no command given");
  EXPECT_EQ(error({"jump"}), "unknown command 'jump'");
  EXPECT_EQ(error({"set"}), "usage: set NAME=VALUE...");
  EXPECT_EQ(error({"set", "fi"}), "'fi' is not NAME=VALUE");
  EXPECT_EQ(error({"set", "fi=six"}), "'six' (in fi=six) is not a number");
  EXPECT_EQ(error({"set", "fi=5", "fi=6"}), "parameter 'fi' given twice");
  EXPECT_EQ(error({"record", "begin", "ee"}), "usage: record start NAME | record stop NAME");
  EXPECT_EQ(error({"fit"}), "usage: fit NAME");
  EXPECT_EQ(error({"stop", "now"}), "usage: stop");
}

TEST(TeachDecide, RepliesGiveTheExitCode) {
  Request stop = parse({"stop"});
  R taken = reply("controller", R::TAKEN);
  taken.command = T::STOP;
  EXPECT_FALSE(complete(stop, {}));
  EXPECT_TRUE(complete(stop, {taken}));
  EXPECT_EQ(decide(stop, {taken}, 2.0).exit_code, kExitTaken);
  const Outcome none = decide(stop, {}, 2.0);
  EXPECT_EQ(none.exit_code, kExitNoReply);
  EXPECT_EQ(none.err, "no reply from controller to STOP within 2 s\n");
  Request exec = parse({"execute", "no_such_primitive"});
  R refused = reply("controller", R::REFUSED, "unknown primitive 'no_such_primitive'");
  refused.command = T::EXECUTE;
  const Outcome r = decide(exec, {refused}, 2.0);
  EXPECT_EQ(r.exit_code, kExitRefused);
  EXPECT_EQ(r.err, "controller refused EXECUTE: unknown primitive 'no_such_primitive'\n");
  // The first reply of a receiver counts (a repeated one is the same anyway).
  EXPECT_EQ(decide(exec, {refused, taken}, 2.0).exit_code, kExitRefused);
}

TEST(TeachDecide, SetParamsIsTakenWhenEveryNameWasSetBySomeReceiver) {
  const Request set = parse({"set", "fi=6", "eta=0.25"});
  const R c = reply("controller", R::TAKEN, "fi = 6", {"fi"});
  const R l = reply("learner", R::TAKEN, "params: eta 0.25", {"eta"});
  EXPECT_EQ(decide(set, {c, l}, 2.0).exit_code, kExitTaken);
  // The learner silent: eta set by no one, the learner may have it: no reply.
  const Outcome silent = decide(set, {c}, 2.0);
  EXPECT_EQ(silent.exit_code, kExitNoReply);
  EXPECT_EQ(silent.err, "no reply from learner within 2 s; not set: eta\n");
  // Only controller names and the learner silent: taken, with a note.
  const Request fi = parse({"set", "fi=6"});
  const Outcome only = decide(fi, {c}, 2.0);
  EXPECT_EQ(only.exit_code, kExitTaken);
  EXPECT_NE(only.err.find("no reply from learner"), std::string::npos);
  // A name no receiver has: refused, named.
  const Request typo = parse({"set", "fii=6"});
  const Outcome unknown = decide(typo, {reply("controller", R::IGNORED), reply("learner", R::IGNORED)}, 2.0);
  EXPECT_EQ(unknown.exit_code, kExitRefused);
  EXPECT_EQ(unknown.err, "unknown parameter 'fii': no receiver (controller, learner) has it\n");
  // A receiver refuses a value: refused with its reason.
  const Outcome bad = decide(set, {reply("controller", R::REFUSED, "controller parameter 'fi' = -1"), l}, 2.0);
  EXPECT_EQ(bad.exit_code, kExitRefused);
  EXPECT_EQ(bad.err, "controller refused SET_PARAMS: controller parameter 'fi' = -1\n");
}

TEST(TeachStatus, NamesWhoIsAliveAndWhoIsSilent) {
  BusSnapshot bus;
  EXPECT_EQ(describeStatus(bus, 2.0).exit_code, kExitNoReply);
  kitt::ttc_status_t c{};
  c.mode = kitt::ttc_status_t::MODE_EXECUTE;
  c.primitive = "ee";
  c.primitive_version = 2;
  c.num_stacks = 1;
  c.stack_names = {"[Tee]"};
  c.weights = {1.0};
  c.force_norm = 12.5;
  c.contact_link = "link_4";
  bus.controller = c;
  const Outcome o = describeStatus(bus, 2.0);
  EXPECT_EQ(o.exit_code, kExitTaken);
  EXPECT_NE(o.out.find("controller: mode EXECUTE ee v2"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("[Tee] 1.00"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("|f_e| 12.5 N on link_4"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("learner: not heard in 2 s"), std::string::npos) << o.out;
  EXPECT_FALSE(statusComplete(bus));
  kitt::learner_status_t l{};
  kitt::learner_primitive_status_t p{};
  p.name = "ee";
  p.version = 3;
  p.num_demonstrations = 5;
  l.primitives = {p};
  l.num_primitives = 1;
  bus.learner = l;
  kitt::lwr_fri_state_t f{};
  f.holding = true;
  f.hold_reason = "not_engaged";
  bus.fri = f;
  EXPECT_TRUE(statusComplete(bus));
  const Outcome all = describeStatus(bus, 2.0);
  EXPECT_NE(all.out.find("learner: idle; primitives ee v3"), std::string::npos) << all.out;
  EXPECT_NE(all.out.find("driver: FRI off, quality unacceptable; holding (not_engaged)"), std::string::npos) << all.out;
  bus.controller->mode = kitt::ttc_status_t::MODE_HELD;
  EXPECT_NE(describeStatus(bus, 2.0).out.find("controller: mode HELD (the driver held the arm)"),
            std::string::npos);
  const Outcome prims = describePrimitives(bus, 2.0);
  EXPECT_EQ(prims.exit_code, kExitTaken);
  EXPECT_EQ(prims.out.rfind("ee v3: 5 demonstrations, queue 0", 0), 0u) << prims.out;
}

TEST(TeachSession, StatusLineAndQuitWords) {
  BusSnapshot bus;
  EXPECT_EQ(statusLine(bus), "controller silent | learner silent | driver silent");
  kitt::ttc_status_t c{};
  c.mode = kitt::ttc_status_t::MODE_EXECUTE;
  c.primitive = "ee";
  c.primitive_version = 2;
  c.execution_time = 1.25;
  c.force_norm = 3.14;
  c.contact_link = "link_4";
  bus.controller = c;
  kitt::learner_status_t l{};
  kitt::learner_primitive_status_t p{};
  p.name = "ee";
  p.version = 2;
  l.primitives = {p};
  bus.learner = l;
  kitt::lwr_fri_state_t f{};
  f.holding = true;
  f.hold_reason = "not_engaged";
  bus.fri = f;
  EXPECT_EQ(statusLine(bus),
            "controller EXECUTE ee v2 1.2 s, |f_e| 3.1 N on link_4 | learner idle, ee v2 | driver "
            "holding (not_engaged)");
  EXPECT_TRUE(isQuit("quit"));
  EXPECT_TRUE(isQuit("  exit "));
  EXPECT_FALSE(isQuit("quit now"));
  EXPECT_FALSE(isQuit("stop"));
}

TEST(TeachSession, ALoneEscIsStopAndEscapeSequencesGoToReadline) {
  // A lone Esc waits (an arrow key's bytes may follow), then, quiet, is STOP.
  std::string pending = "\x1b";
  KeyDecision d = decideKeys(pending, false);
  EXPECT_FALSE(d.stop);
  EXPECT_EQ(d.to_readline, "");
  EXPECT_EQ(pending, "\x1b");
  d = decideKeys(pending, true);
  EXPECT_TRUE(d.stop);
  EXPECT_EQ(d.to_readline, "");
  EXPECT_EQ(pending, "");
  // Arrow keys and Alt-b: the whole sequence to readline, no STOP, quiet or not.
  for (const std::string keys : {"\x1b[A", "\x1bOB", "\x1b" "b", "\x1b[1;5C"}) {
    pending = keys;
    d = decideKeys(pending, true);
    EXPECT_FALSE(d.stop);
    EXPECT_EQ(d.to_readline, keys);
    EXPECT_EQ(pending, "");
  }
  // Typing: to readline.
  pending = "stop\r";
  d = decideKeys(pending, false);
  EXPECT_FALSE(d.stop);
  EXPECT_EQ(d.to_readline, "stop\r");
  pending.clear();
  EXPECT_FALSE(decideKeys(pending, true).stop);
}

TEST(TeachSession, ThePromptCarriesTheStatusCutToTheTerminal) {
  BusSnapshot bus;
  EXPECT_EQ(statusPrompt(bus, 0),
            "[controller silent | learner silent | driver silent] kitt> ");
  EXPECT_EQ(statusPrompt(bus, 200), statusPrompt(bus, 0));
  // 60 columns: 36 for the prompt (24 left for typing), the status cut with "...".
  const std::string cut = statusPrompt(bus, 60);
  EXPECT_EQ(cut, "[controller silent | lear...] kitt> ");
  EXPECT_EQ(cut.size(), 36u);
  kitt::ttc_status_t c{};
  c.mode = kitt::ttc_status_t::MODE_TEACH;
  bus.controller = c;
  EXPECT_EQ(statusPrompt(bus, 0).rfind("[controller TEACH, |f_e| 0.0 N | ", 0), 0u);
}

// A receiver on the same memq bus that drops the first two copies of each command and answers
// the third (and every later copy) with the same reply.
struct LossyReceiver {
  lcm::LCM* lcm = nullptr;
  int copies = 0;
  void onCommand(const lcm::ReceiveBuffer*, const std::string&, const kitt::teach_command_t* c) {
    if (++copies < 3) return;
    R r{};
    r.num_params = 0;
    r.sequence = c->sequence;
    r.command = c->command;
    r.receiver = "controller";
    r.result = c->primitive == "ee" ? R::TAKEN : R::REFUSED;
    r.reason = c->primitive == "ee" ? "" : "unknown primitive '" + c->primitive + "'";
    lcm->publish(channels::kTeachReply, &r);
  }
};

TEST(TeachNodeTest, ResendsUntilTheReplyAndGivesUpAtTheDeadline) {
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  TeachNode node(lcm);
  // Nobody answers: 4 after the deadline, with resends meanwhile.
  const Outcome silent = node.run(parse({"stop"}), 77, 0.3, 0.05);
  EXPECT_EQ(silent.exit_code, kExitNoReply);
  EXPECT_GE(node.sent(), 3);
  LossyReceiver receiver{&lcm};
  lcm.subscribe(channels::kTeachCommand, &LossyReceiver::onCommand, &receiver);
  const Outcome taken = node.run(parse({"execute", "ee"}), 78, 10.0, 0.01);
  EXPECT_EQ(taken.exit_code, kExitTaken) << taken.err;
  EXPECT_EQ(node.sent(), 3);  // stopped resending at the reply
  receiver.copies = 0;
  const Outcome refused = node.run(parse({"execute", "no_such_primitive"}), 79, 10.0, 0.01);
  EXPECT_EQ(refused.exit_code, kExitRefused);
  EXPECT_EQ(refused.err, "controller refused EXECUTE: unknown primitive 'no_such_primitive'\n");
  // A reply to another sequence does not count.
  receiver.copies = -1000;
  R stale{};
  stale.num_params = 0;
  stale.sequence = 1;
  stale.command = T::STOP;
  stale.receiver = "controller";
  stale.result = R::TAKEN;
  lcm.publish(channels::kTeachReply, &stale);
  EXPECT_EQ(node.run(parse({"stop"}), 80, 0.2, 0.05).exit_code, kExitNoReply);
}

}  // namespace
}  // namespace kitt::teach
