// kitt-session's pieces that need no running robot: the scenario reader and the supervisor.

#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "kitt/test/paths.hpp"
#include "kitt/teach_command_t.hpp"
#include "process_group.hpp"
#include "session.hpp"

namespace kitt::tools {
namespace {

namespace fs = std::filesystem;

class SessionTest : public ::testing::Test {
 protected:
  fs::path dir_ = fs::temp_directory_path() / ("kitt_session_test_" + std::to_string(::getpid()));
  void SetUp() override { fs::create_directories(dir_); }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
};

TEST_F(SessionTest, ReadsAScenario) {
  const std::string path = write("s.yaml", R"(
name: ee-refine
description: correct the release position
sim: [--scenario, scenarios/sim/x.yaml]
phases:
  - name: execute
    repeat: 3
    send:
      - {command: SET_PARAMS, params: {fi: 5, fs: 15}}
      - {command: EXECUTE, primitive: ee}
    until:
      execution_finished: true
      primitive_version: {name: ee, increase: 1}
      command_taken: controller
    timeout: 90
)");
  const ScenarioSpec s = loadScenario(path);
  EXPECT_EQ(s.name, "ee-refine");
  ASSERT_EQ(s.phases.size(), 1U);
  const PhaseSpec& p = s.phases[0];
  EXPECT_EQ(p.repeat, 3);
  EXPECT_EQ(p.timeout, 90.0);
  ASSERT_EQ(p.send.size(), 2U);
  EXPECT_EQ(p.send[0].command, kitt::teach_command_t::SET_PARAMS);
  ASSERT_EQ(p.send[0].params.size(), 2U);
  EXPECT_EQ(p.send[0].params[1].first, "fs");
  EXPECT_EQ(p.send[0].params[1].second, 15.0);
  EXPECT_EQ(p.send[1].primitive, "ee");
  EXPECT_TRUE(p.until.execution_finished);
  EXPECT_EQ(*p.until.version_name, "ee");
  EXPECT_EQ(p.until.version_increase, 1);
  EXPECT_EQ(*p.until.command_taken, "controller");
  EXPECT_EQ(s.process_args.at("sim").size(), 2U);
}

// {cue: NAME} sends a cue for the simulated human instead of a command; only the lockstep sim
// has that human, so the other robots refuse the scenario naming the phase.
TEST_F(SessionTest, ACueIsReadAndOnlyTheSimTakesIt) {
  const ScenarioSpec s = loadScenario(write("cue.yaml", R"(
name: touch
phases:
  - name: grasp by touch
    send:
      - {command: EXECUTE, primitive: ee}
      - {cue: grasp}
    until: {controller_mode: WAIT_RELEASE}
)"));
  ASSERT_EQ(s.phases[0].send.size(), 2U);
  EXPECT_TRUE(s.phases[0].send[0].cue.empty());
  EXPECT_EQ(s.phases[0].send[1].cue, "grasp");
  EXPECT_EQ(robotRefusal(s, SessionRobot::kSim), "");
  const std::string why = robotRefusal(s, SessionRobot::kFriSim);
  EXPECT_NE(why.find("phase 'grasp by touch' cues the simulated human ('grasp', SIM_CUE)"),
            std::string::npos)
      << why;
  KITT_EXPECT_THROW_MSG(
      loadScenario(write("g.yaml", "name: x\nphases:\n  - send: [{cue: a, command: STOP}]\n")),
      "g.yaml: phases[0].send[0]: a cue for the human is not a command");
}

TEST_F(SessionTest, ScenarioErrorsNameFileAndKey) {
  KITT_EXPECT_THROW_MSG(loadScenario((dir_ / "missing.yaml").string()),
                        "missing.yaml: cannot open scenario file");
  KITT_EXPECT_THROW_MSG(loadScenario(write("a.yaml", "name: x\nphases: [\n")), "a.yaml: YAML error");
  KITT_EXPECT_THROW_MSG(loadScenario(write("b.yaml", "name: x\n")),
                        "b.yaml: top level: 'phases' must be a non-empty list");
  KITT_EXPECT_THROW_MSG(
      loadScenario(write("c.yaml", "name: x\nphases:\n  - send: [{command: JUMP}]\n")),
      "c.yaml: phases[0].send[0]: unknown command 'JUMP'");
  KITT_EXPECT_THROW_MSG(
      loadScenario(write("d.yaml", "name: x\nphases:\n  - until: {teleport: true}\n")),
      "d.yaml: phases[0].until.teleport: unknown condition");
  KITT_EXPECT_THROW_MSG(
      loadScenario(write("e.yaml", "name: x\nphases:\n  - until: {controller_mode: DANCE}\n")),
      "e.yaml: phases[0].until.controller_mode: unknown mode 'DANCE'");
  KITT_EXPECT_THROW_MSG(loadScenario(write("f.yaml", "name: x\nphases:\n  - timeout: -1\n")),
                        "f.yaml: phases[0].timeout: must be > 0 s");
}

TEST_F(SessionTest, SupervisorReportsHowChildrenEnd) {
  ProcessGroup group;
  const std::string log = (dir_ / "child.log").string();
  group.start({"quitter", {"/bin/sh", "-c", "echo hello; exit 3"}, log});
  ChildExit exited;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!group.pollExited(exited)) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline);
    std::this_thread::yield();
  }
  EXPECT_EQ(exited.name, "quitter");
  EXPECT_FALSE(exited.running);
  EXPECT_EQ(exited.exit_code, 3);
  EXPECT_EQ(exited.describe(), "quitter exited with status 3");
  EXPECT_NE(ProcessGroup::tail(log, 5).find("hello"), std::string::npos);
}

TEST_F(SessionTest, SupervisorStopsChildrenAndKillsStubbornOnes) {
  ProcessGroup group;
  group.start({"polite", {"/bin/sleep", "100"}, (dir_ / "p.log").string()});
  const std::string log = (dir_ / "s.log").string();
  group.start({"stubborn", {"/bin/sh", "-c", "trap '' TERM; echo ready; while :; do sleep 0.05; done"},
               log});
  // Signal only once the shell ignores SIGTERM.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (ProcessGroup::tail(log, 1).find("ready") == std::string::npos) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline);
    std::this_thread::yield();
  }
  const auto exits = group.stopAll(0.5);
  ASSERT_EQ(exits.size(), 2U);
  EXPECT_EQ(exits[0].signal, SIGTERM);
  EXPECT_EQ(exits[1].signal, SIGKILL);
}

TEST_F(SessionTest, SupervisorSaysWhenAnExecutableIsMissing) {
  ProcessGroup group;
  KITT_EXPECT_THROW_MSG(group.start({"ghost", {"/nonexistent/kitt-ghost"}, (dir_ / "g.log").string()}),
                        "cannot start ghost (/nonexistent/kitt-ghost)");
}

}  // namespace
}  // namespace kitt::tools
