// The operator session of the README (README.md "An operator session with kitt-teach",
// controller/README.md), done with kitt-teach only against the real processes: kitt-sim
// (--rate 1), kitt-controller and kitt-learner over udpm in a private network namespace.
// kitt-teach cannot push the arm: the operator's hand is the simulator's push (SIM_PUSH, sent by
// this test), on the flange in teach mode (each demonstration) and during the execution (the
// correction). Steps and what is asserted:
//  - `set fi=5 fs=15 eta=0.9` taken by both receivers; `home` taken, the arm homes (mode HOME,
//    then IDLE);
//  - `teach` taken; five times `record start ee` / a 20 N push along +y for 1 s / `record stop
//    ee`, each taken, the flange moved by the push (> 1 cm) and the demonstration reached the
//    learner (LEARNER_STATUS: 1..5 demonstrations of ee); between two recordings the arm is
//    pushed back (not recorded); `stop` taken (mode IDLE);
//  - `fit ee` taken; ee v1 published; `primitives` lists ee v1 with 5 demonstrations;
//  - `execute ee` taken (executing ee v1, mode EXECUTE); a 25 N push on the flange along -x
//    for 0.5 s during the run (felt by the controller: |f_e| > 5 N); the corrected execution
//    ends (mode IDLE) and refines ee: ee v2 published;
//  - `stop` taken; the controller is IDLE.
// On a loaded machine the free-running simulator may hold the arm when a command comes late
// (stale commands): the controller then shows mode HELD and ends what runs, unrecorded (its
// documented recovery); the learner's socket may drop the one DEMONSTRATION message (udpm);
// and the correcting push may come only after the short run ended. The operator would repeat
// the step: so does the test (TEACH again, the demonstration again, the execution again until
// the controller sends its REFINEMENT; at most 3 repeats in all, counted and printed).
// Every wait is a deadline on the bus or a child's exit, never a sleep.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "kitt/core/channels.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/ttc_status_t.hpp"
#include "kitt/test/teach_process.hpp"

namespace kitt::teach {
namespace {

using test_process::TeachProcess;
using test_process::ToolRun;
using Ttc = kitt::ttc_status_t;

// The controller's mode changes on TTC_STATUS, with their robot time.
struct ModeLog {
  void onTtc(const lcm::ReceiveBuffer*, const std::string&, const kitt::ttc_status_t* m) {
    if (m->mode != mode) {
      mode = m->mode;
      changes += " mode " + std::to_string(static_cast<int>(m->mode)) + "@" +
                 std::to_string(static_cast<double>(m->utime) * 1e-6);
      if (m->mode == Ttc::MODE_HELD) ++holds;
    }
  }
  int8_t mode = -1;
  int holds = 0;
  std::string changes;
};

class OperatorSession : public TeachProcess {
 protected:
  void SetUp() override {
    TeachProcess::SetUp();
    if (lcm_) lcm_->subscribe(channels::kTtcStatus, &ModeLog::onTtc, &modes_);
  }

  std::string history() {
    std::string s = "controller modes:" + modes_.changes + "\ndemonstrations seen:";
    for (const auto& d : bus_->demonstrations) {
      s += " " + d.primitive + (d.kind == kitt::demonstration_t::KIND_REFINEMENT ? "/R" : "/B");
    }
    s += "\nlearner events:";
    for (const std::string& e : bus_->learner_events) s += "\n  " + e;
    return s + "\n" + logs();
  }

  // TEACH again after the controller left it (a driver hold under load: mode HELD ends what
  // runs; TEACH is refused until the driver follows again), as the operator would.
  void teachAgain() {
    ++repeats_;
    ToolRun r;
    for (int attempt = 0; attempt < 20; ++attempt) {
      r = teach({"teach"}, 5.0);
      if (r.exit_code == 0) break;
      const int64_t t = bus_->ttc.utime;
      waitFor([&] { return bus_->ttc.utime > t + 200'000; }, 5.0);
    }
    ASSERT_EQ(r.exit_code, 0) << r.output << history();
    // TEACH tares first (the arm held still, controller/README.md): hands off until it is done.
    ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode == Ttc::MODE_TEACH && !bus_->ttc.taring; },
                        10.0))
        << history();
  }

  ModeLog modes_;
  int repeats_ = 0;
  std::vector<double> moved_;  // m, the flange's displacement by each recorded push
  // kitt-teach WORDS, which must be taken (exit 0) with @p expect in its output.
  void taken(const std::vector<std::string>& words, const std::string& expect = "") {
    const ToolRun r = teach(words, 5.0);
    std::string line;
    for (const std::string& w : words) line += w + " ";
    ASSERT_EQ(r.exit_code, 0) << line << ": " << r.output << history();
    ASSERT_NE(r.output.find(expect), std::string::npos) << line << ": " << r.output;
  }

  // A push of @p force (N, world) on the flange for @p duration s: resent until the controller
  // feels it (|f_e| above 5 N on TTC_STATUS; a datagram may be lost), then waited out in robot
  // time (TTC_STATUS utime) and until |f_e| is back under 2 N.
  void push(double fx, double fy, double duration) {
    kitt::sim_push_t p{};
    p.link = "link_7";
    p.force[0] = fx;
    p.force[1] = fy;
    p.duration = duration;
    bool felt = false;
    for (int attempt = 0; attempt < 5 && !felt; ++attempt) {
      p.utime = bus_->ttc.utime;
      lcm_->publish(channels::kSimPush, &p);
      felt = waitFor([&] { return bus_->ttc.force_norm > 5.0; }, 2.0);
    }
    ASSERT_TRUE(felt) << "the push was not felt\n" << logs();
    const int64_t felt_at = bus_->ttc.utime;
    ASSERT_TRUE(waitFor(
        [&] {
          return bus_->ttc.utime > felt_at + static_cast<int64_t>(duration * 1e6) &&
                 bus_->ttc.force_norm < 2.0;
        },
        duration + 20.0))
        << "the push did not end\n" << logs();
  }

  double flangeY() const { return bus_->ttc.ee_position_measured[1]; }

  int learnerDemonstrations(const std::string& name) const {
    for (const auto& p : bus_->learner.primitives) {
      if (p.name == name) return p.num_demonstrations;
    }
    return 0;
  }

  int refinements() const {
    int n = 0;
    for (const auto& d : bus_->demonstrations) {
      n += d.primitive == "ee" && d.kind == kitt::demonstration_t::KIND_REFINEMENT ? 1 : 0;
    }
    return n;
  }

  bool published(const std::string& name, int version) const {
    for (const auto& p : bus_->primitives) {
      if (p.name == name && p.version >= version) return true;
    }
    for (const auto& p : bus_->learner.primitives) {
      if (p.name == name && p.version >= version) return true;
    }
    return false;
  }
};

TEST_F(OperatorSession, TeachRecordFiveFitExecuteCorrectStop) {
  ASSERT_NO_FATAL_FAILURE(startSim());
  ASSERT_NO_FATAL_FAILURE(startController());
  ASSERT_NO_FATAL_FAILURE(startLearner());

  ASSERT_NO_FATAL_FAILURE(taken({"set", "fi=5", "fs=15", "eta=0.9"}));
  ASSERT_NO_FATAL_FAILURE(taken({"home"}, "controller took HOME"));
  ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode == Ttc::MODE_HOME; }, 10.0)) << logs();
  ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode == Ttc::MODE_IDLE; }, 30.0))
      << "not home\n" << logs();

  ASSERT_NO_FATAL_FAILURE(taken({"teach"}, "controller took TEACH"));
  ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode == Ttc::MODE_TEACH && !bus_->ttc.taring; },
                      10.0))
      << logs();
  for (int k = 1; k <= 5; ++k) {
    SCOPED_TRACE("demonstration " + std::to_string(k));
    if (bus_->ttc.mode != Ttc::MODE_TEACH) {
      ASSERT_NO_FATAL_FAILURE(teachAgain());
    }
    ASSERT_NO_FATAL_FAILURE(taken({"record", "start", "ee"}, "controller took RECORD_START"));
    const double y0 = flangeY();
    const int holds = modes_.holds;
    ASSERT_NO_FATAL_FAILURE(push(0.0, 20.0, 1.0));  // the operator's hand guides the flange
    if (modes_.holds > holds) {
      // The driver held during the recording: it ended, unpublished. Again, from TEACH.
      ASSERT_LT(repeats_, 3) << "too many driver holds\n" << history();
      --k;
      continue;
    }
    moved_.push_back(flangeY() - y0);
    // Measured 1.4 to 8.6 cm over 9 runs (the force estimate may place the contact on the
    // wrist rather than the flange, which moves it less).
    EXPECT_GT(flangeY() - y0, 0.01) << "the push did not move the flange\n" << history();
    ASSERT_NO_FATAL_FAILURE(taken({"record", "stop", "ee"}, "controller took RECORD_STOP"));
    if (!waitFor([&] { return learnerDemonstrations("ee") == k; }, 15.0)) {
      // DEMONSTRATION goes once over udpm: under load the learner's socket may drop it (it
      // then never stores it). The operator sees the count and records again.
      ASSERT_EQ(learnerDemonstrations("ee"), k - 1) << history();
      ASSERT_LT(repeats_, 3) << "too many repeats\n" << history();
      ++repeats_;
      ASSERT_NO_FATAL_FAILURE(push(0.0, -20.0, 1.0));
      --k;
      continue;
    }
    ASSERT_NO_FATAL_FAILURE(push(0.0, -20.0, 1.0));  // back to the start, not recorded
  }
  ASSERT_NO_FATAL_FAILURE(taken({"stop"}, "controller took STOP"));
  ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode == Ttc::MODE_IDLE; }, 10.0)) << logs();

  ASSERT_NO_FATAL_FAILURE(taken({"fit", "ee"}, "learner took FIT"));
  ASSERT_TRUE(waitFor([&] { return published("ee", 1); }, 60.0)) << "no ee v1\n" << logs();
  ASSERT_NO_FATAL_FAILURE(taken({"primitives"}, "ee v1: 5 demonstrations"));

  // The execution with its correction, again when it was not corrected (a hold ended it, or
  // under load the push came after the run). After a hold EXECUTE is refused until the driver
  // follows again: resent then.
  bool refined = false;
  for (int attempt = 0; attempt < 4 && !refined; ++attempt) {
    ToolRun execute;
    for (int k = 0; k < 20; ++k) {
      execute = teach({"execute", "ee"}, 5.0);
      if (execute.exit_code == 0) break;
      const int64_t t = bus_->ttc.utime;
      waitFor([&] { return bus_->ttc.utime > t + 200'000; }, 5.0);
    }
    ASSERT_EQ(execute.exit_code, 0) << execute.output << history();
    EXPECT_NE(execute.output.find(attempt == 0 ? "controller took EXECUTE: executing ee v1"
                                               : "controller took EXECUTE: executing ee v"),
              std::string::npos)
        << execute.output;
    ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode == Ttc::MODE_EXECUTE; }, 10.0))
        << history();
    // The correction: once the primitive runs (after the approach to its start).
    waitFor([&] { return bus_->ttc.execution_time > 0.2 || bus_->ttc.mode != Ttc::MODE_EXECUTE; },
            30.0);
    if (bus_->ttc.mode == Ttc::MODE_EXECUTE) {
      ASSERT_NO_FATAL_FAILURE(push(-25.0, 0.0, 0.5));
    }
    ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode != Ttc::MODE_EXECUTE; }, 30.0))
        << "the execution did not end\n" << history();
    // The controller sends the corrected run (REFINEMENT) as the run ends; the learner then
    // publishes v2 (seen on PRIMITIVE or on its 1 Hz LEARNER_STATUS: this monitor may miss a
    // message under load).
    refined = waitFor([&] { return refinements() > 0 || published("ee", 2); }, 30.0);
    if (!refined) {
      ASSERT_LT(repeats_, 3) << "too many repeats\n" << history();
      ++repeats_;
    }
  }
  ASSERT_TRUE(refined) << history();
  ASSERT_TRUE(waitFor([&] { return published("ee", 2); }, 60.0))
      << "the corrected execution did not refine ee\n" << history();

  ASSERT_NO_FATAL_FAILURE(taken({"stop"}, "controller took STOP"));
  EXPECT_TRUE(waitFor([&] { return bus_->ttc.mode == Ttc::MODE_IDLE; }, 5.0)) << logs();
  EXPECT_TRUE(sim_->running() && controller_->running() && learner_->running()) << logs();
  RecordProperty("repeated_steps", repeats_);
  std::printf("steps repeated: %d; controller modes:%s\nflange moved by "
              "the recorded pushes (m):",
              repeats_, modes_.changes.c_str());
  for (const double d : moved_) std::printf(" %.4f", d);
  std::printf("\n");
}

}  // namespace
}  // namespace kitt::teach
