// The teaching session as `./kitt demo` runs it by default: every scenario with the realistic
// sensing and hand of its sensing block (sim/README.md, "Sensing": biased, noisy external
// torques, a model error, cycle jitter, a hand that grips along the link, trembles and reacts
// late). session_test checks the same scenarios with ideal sensing.
// - The session runs to its end: every phase's condition comes true.
// - No phantom contact: while the human has not touched the robot for 0.3 s, the controller
//   never reports a contact in teach or execute mode, although the bias alone is above most
//   joints' thresholds. The same check finds contacts in a batch session whose controller does
//   not tare (tare_time 0): it can fail.
// - Every TEACH and every TTC EXECUTE tares, none gives up.
// - The claims under realistic sensing: what `./kitt demo` measures, PASS or FAIL, each value
//   within a factor 2 of the measured one (the session is reproducible; the reasons of the
//   FAILs are in README.md's claims table).

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "kitt/sim_world_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/test/paths.hpp"
#include "kitt/ttc_status_t.hpp"

namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kScenarios = {"batch", "ee-refine", "elbow-refine", "thresholds",
                                             "impedance"};

// What one log says about contacts, tares and commands.
struct ContactAudit {
  int phantom = 0;          ///< contacts in TEACH / EXECUTE with the human away for 0.3 s
  int judged = 0;           ///< statuses judged (teach / execute, not taring, human away)
  int tares = 0;            ///< the controller's count at the end of the log
  int tare_failures = 0;
  int taring_commands = 0;  ///< TEACH and EXECUTE (not impedance) commands
};

ContactAudit audit(const fs::path& path) {
  ContactAudit a;
  std::vector<std::pair<int64_t, bool>> world;  // (utime, human active)
  struct Status {
    int64_t utime;
    int8_t mode;
    bool taring;
    bool contact;
  };
  std::vector<Status> statuses;
  lcm::LogFile log(path.string(), "r");
  EXPECT_TRUE(log.good()) << path;
  if (!log.good()) return a;
  for (const lcm::LogEvent* ev = log.readNextEvent(); ev != nullptr; ev = log.readNextEvent()) {
    if (ev->channel == "SIM_WORLD") {
      kitt::sim_world_t w;
      if (w.decode(ev->data, 0, ev->datalen) == ev->datalen) {
        world.emplace_back(w.utime, w.human_active);
      }
    } else if (ev->channel == "TTC_STATUS") {
      kitt::ttc_status_t m;
      if (m.decode(ev->data, 0, ev->datalen) != ev->datalen) continue;
      statuses.push_back({m.utime, m.mode, m.taring != 0, !m.contact_link.empty()});
      a.tares = m.tares;
      a.tare_failures = m.tare_failures;
    } else if (ev->channel == "TEACH_COMMAND") {
      kitt::teach_command_t c;
      if (c.decode(ev->data, 0, ev->datalen) != ev->datalen) continue;
      bool impedance = false;
      for (size_t i = 0; i < c.param_names.size(); ++i) {
        impedance = impedance || (c.param_names[i] == "impedance" && c.param_values[i] != 0.0);
      }
      if (c.command == kitt::teach_command_t::TEACH ||
          (c.command == kitt::teach_command_t::EXECUTE && !impedance)) {
        ++a.taring_commands;
      }
    }
  }
  // A status is judged when no SIM_WORLD (10 Hz) within [t - 0.3 s, t + 0.15 s] shows the human
  // active: the hand was away for 0.3 s and did not touch before the next world message.
  std::vector<int64_t> active;
  for (const auto& [t, on] : world) {
    if (on) active.push_back(t);
  }
  for (const Status& s : statuses) {
    const bool acts = s.mode == kitt::ttc_status_t::MODE_TEACH ||
                      s.mode == kitt::ttc_status_t::MODE_EXECUTE;
    if (!acts || s.taring) continue;
    const auto it = std::lower_bound(active.begin(), active.end(), s.utime - 300000);
    if (it != active.end() && *it <= s.utime + 150000) continue;
    ++a.judged;
    if (s.contact) ++a.phantom;
  }
  return a;
}

class RealisticSession : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    run_ = fs::temp_directory_path() / ("kitt_realistic_" + std::to_string(::getpid()));
    fs::remove_all(run_);
    if (::geteuid() != 0) return;
    fs::create_directories(run_ / "no-tare");
    // The broken variant beside it: batch with a controller that does not tare.
    const fs::path broken = run_ / "batch-no-tare.yaml";
    {
      std::ifstream in(kitt::test::sourcePath("scenarios/batch.yaml"));
      std::stringstream text;
      text << in.rdbuf();
      // Its first two demonstrations only: what the check judges is teaching with the human
      // away, and the rest of batch would add minutes of the machine's time to the suite.
      std::string s = text.str();
      s = s.substr(0, s.find("  - name: bring the arm to the grasp position 3\n"));
      const std::string phases = "phases:\n";
      s.insert(s.find(phases) + phases.size(),
               "  - name: no tare\n"
               "    send: [{command: SET_PARAMS, params: {tare_time: 0}}]\n"
               "    until: {command_taken: controller}\n"
               "    timeout: 30\n");
      std::ofstream out(broken);
      out << s;
    }
    std::thread other([broken] {
      rc_broken_ = session(run_ / "no-tare", {broken.string()});
    });
    std::vector<std::string> files;
    for (const std::string& name : kScenarios) {
      files.push_back(kitt::test::sourcePath("scenarios/" + name + ".yaml"));
    }
    rc_ = session(run_, files);
    other.join();
  }
  static int session(const fs::path& run, const std::vector<std::string>& files) {
    std::string cmd = kitt::test::binDir() + "/kitt-session --netns --relay --run-dir " +
                      run.string();
    for (const std::string& f : files) cmd += " " + f;
    cmd += " > " + run.string() + ".out 2>&1";
    return std::system(cmd.c_str());
  }
  static void TearDownTestSuite() {
    if (rc_ == 0 && !::testing::UnitTest::GetInstance()->failed_test_count()) {
      fs::remove_all(run_);
      fs::remove(run_.string() + ".out");
      fs::remove((run_ / "no-tare").string() + ".out");
    }
  }
  void SetUp() override {
    ASSERT_EQ(::geteuid(), 0) << "the session test needs root for its private network namespace";
  }
  static fs::path run_;
  static int rc_;
  static int rc_broken_;
};
fs::path RealisticSession::run_;
int RealisticSession::rc_ = -1;
int RealisticSession::rc_broken_ = -1;

TEST_F(RealisticSession, RunsToTheEnd) {
  EXPECT_EQ(rc_, 0) << "kitt-session failed; its output is in " << run_.string() << ".out";
  for (const std::string& name : kScenarios) {
    EXPECT_TRUE(fs::exists(run_ / (name + ".lcmlog"))) << name;
  }
}

TEST_F(RealisticSession, NoPhantomContactAndEveryCommandTares) {
  ASSERT_EQ(rc_, 0);
  int judged = 0;
  for (const std::string& name : kScenarios) {
    const ContactAudit a = audit(run_ / (name + ".lcmlog"));
    std::printf("%-12s judged %6d statuses with the human away: %d contacts; %d tares for %d "
                "TEACH/EXECUTE, %d given up\n",
                name.c_str(), a.judged, a.phantom, a.tares, a.taring_commands, a.tare_failures);
    EXPECT_EQ(a.phantom, 0) << name;
    EXPECT_EQ(a.tares, a.taring_commands) << name;
    EXPECT_EQ(a.tare_failures, 0) << name;
    judged += a.judged;
  }
  // Most of the session is judged: executions and teaching without the hand on the robot.
  EXPECT_GT(judged, 80000);  // measured 162,438: half of it
}

// The same check on the batch session whose controller does not tare: the bias is a contact.
TEST_F(RealisticSession, WithoutTheTareTheCheckFindsPhantomContacts) {
  const fs::path log = run_ / "no-tare" / "batch.lcmlog";
  ASSERT_TRUE(fs::exists(log)) << "the no-tare session wrote no log (rc " << rc_broken_ << ", "
                               << (run_ / "no-tare").string() << ".out)";
  const ContactAudit a = audit(log);
  std::printf("batch without tare: judged %d statuses with the human away: %d contacts\n",
              a.judged, a.phantom);
  EXPECT_GT(a.judged, 1000);  // measured 2,137 (two demonstrations): half of it
  EXPECT_GT(a.phantom, a.judged / 2);
  EXPECT_EQ(a.tares, 0);
}

// The claims as ./kitt demo measures them under realistic sensing (README.md's claims table,
// the realistic column): the result, and the value within a factor 2.
TEST_F(RealisticSession, TheClaimsAsMeasured) {
  ASSERT_EQ(rc_, 0);
  const fs::path json = run_ / "claims.json";
  std::string cmd = kitt::test::binDir() + "/kitt-report --no-figures --out " +
                    (run_ / "report").string() + " --claims-json " + json.string();
  for (const std::string& name : kScenarios) cmd += " " + (run_ / (name + ".lcmlog")).string();
  cmd += " > " + (run_ / "report.out").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "kitt-report failed: " << (run_ / "report.out");
  std::ifstream in(json);
  const nlohmann::json rows = nlohmann::json::parse(in);
  // key -> (result, measured value) of the realistic run (README.md says why each FAILs).
  const std::map<std::string, std::pair<std::string, double>> expected = {
      {"batch", {"PASS", 0.0}},
      {"reach", {"FAIL", 0.0185}},
      {"first3", {"PASS", 0.0}},
      {"z", {"FAIL", 0.0184}},
      // batch: the taught release's end offset; ee-refine: the refined primitive, whose
      // corrections' recordings end before the hand has pressed the part down.
      {"place:batch", {"PASS", 0.0}},
      {"place:ee-refine", {"FAIL", 0.0235}},
      {"elbow", {"PASS", 0.0}},
      {"fs30", {"FAIL", 0.0}},
      {"fifs5", {"PASS", 0.0}},
      {"fifs5err", {"FAIL", 0.0595}},
      {"smooth", {"PASS", 0.0}},
      {"impedance", {"PASS", 0.0}},
  };
  std::map<std::string, int> judged;
  for (const auto& row : rows) {
    const std::string key = row.at("key");
    const std::string result = row.at("result");
    if (result == "n.a.") continue;
    ++judged[key == "place" ? key + ":" + row.at("log").get<std::string>() : key];
    std::printf("claim %-9s %s %s: %s\n", key.c_str(), result.c_str(),
                row.at("log").get<std::string>().c_str(),
                row.at("measured").get<std::string>().c_str());
    EXPECT_EQ(row.at("sensing").get<std::string>(), "realistic sensing") << key;
    const std::string log = row.at("log").get<std::string>();
    const auto e = expected.find(key == "place" ? key + ":" + log : key);
    ASSERT_NE(e, expected.end()) << "claim " << key << " (" << log << ") has no realistic "
                                 << "expectation";
    EXPECT_EQ(result, e->second.first) << key << ": " << row.at("measured").get<std::string>();
    if (e->second.second > 0.0 && row.at("value").is_number()) {
      const double v = row.at("value").get<double>();
      EXPECT_GT(std::abs(v), 0.5 * e->second.second) << key;
      EXPECT_LT(std::abs(v), 2.0 * e->second.second) << key;
    }
  }
  for (const auto& [key, e] : expected) EXPECT_GE(judged[key], 1) << "no verdict for " << key;
}

}  // namespace
