// kitt-learn end to end: every bad-input path (message naming file, line and problem, exit
// code != 0, no output file) and the fit -> generate -> refine -> info round trip.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "kitt/learner/demonstration.hpp"
#include "kitt/learner/model_file.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::learner {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int code = -1;
  std::string output;
};

Outcome run(const std::string& args) {
  const std::string cmd = test::binDir() + "/kitt-learn " + args + " 2>&1";
  Outcome r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
  return r;
}

std::string data(const std::string& name) {
  return test::sourcePath("tests/data/learner/" + name);
}

std::string goodDemos() {
  std::string s;
  for (int k = 1; k <= 5; ++k) s += " " + data("pick_place_" + std::to_string(k) + ".csv");
  return s;
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("kitt_learn_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string out(const std::string& name) const { return (dir_ / name).string(); }

  // A fit that must fail with @p message, leaving no output file.
  void expectFitFails(const std::string& files, const std::string& message) {
    const Outcome r = run("fit --states 7 --out " + out("m.json") + " " + files);
    EXPECT_NE(r.code, 0) << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out("m.json")));
    // No temporary file left behind either.
    EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator{}), 0);
  }

  fs::path dir_;
};

TEST_F(Cli, MissingFile) {
  expectFitFails(data("pick_place_1.csv") + " " + out("nope.csv"), "nope.csv: no such file");
}

TEST_F(Cli, RaggedRow) { expectFitFails(data("ragged.csv"), "ragged.csv:4: expected 4 cells"); }

TEST_F(Cli, NonNumericCell) {
  expectFitFails(data("nonnumeric.csv"), "nonnumeric.csv:3: column 'y': 'abc' is not a number");
}

TEST_F(Cli, NaN) { expectFitFails(data("nan.csv"), "nan.csv:5: column 'x': nan is not finite"); }

TEST_F(Cli, FewerSamplesThanStates) {
  expectFitFails(data("short.csv"), "short.csv: 4 samples, fewer than the 7 states");
}

TEST_F(Cli, NonMonotonicTime) {
  expectFitFails(data("nonmonotonic.csv"), "nonmonotonic.csv:6: time 0.025 does not increase");
}

TEST_F(Cli, InconsistentDimensions) {
  expectFitFails(data("pick_place_1.csv") + " " + data("twodims.csv"),
                 "twodims.csv:1: dimensions (x,y) differ from");
}

TEST_F(Cli, EmptyFileAndBadHeader) {
  expectFitFails(data("empty.csv"), "empty.csv:1: empty file");
  expectFitFails(data("badheader.csv"), "badheader.csv:1: header: first column must be 't'");
}

TEST_F(Cli, BadOptions) {
  Outcome r = run("fit --states 0 --out " + out("m.json") + goodDemos());
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("num_states = 0"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out("m.json")));
  r = run("info " + out("absent.json"));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("absent.json: no such file"), std::string::npos) << r.output;
  r = run("frobnicate");
  EXPECT_NE(r.code, 0);
}

TEST_F(Cli, CorruptedModelIsDetected) {
  ASSERT_EQ(run("fit --out " + out("m.json") + goodDemos()).code, 0);
  std::string text = readFile(out("m.json"));
  const auto pos = text.find("\"log_likelihood\": ");
  ASSERT_NE(pos, std::string::npos);
  text[pos + 19] = text[pos + 19] == '1' ? '2' : '1';
  std::ofstream(out("m.json"), std::ios::trunc) << text;
  const Outcome r = run("generate " + out("m.json") + " --out " + out("t.csv"));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("checksum mismatch"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out("t.csv")));
}

TEST_F(Cli, FitGenerateRefineInfoRoundTrip) {
  Outcome r = run("fit --states 7 --mixtures 1 --name ee --out " + out("m1.json") + goodDemos());
  ASSERT_EQ(r.code, 0) << r.output;
  const PrimitiveModel m1 = readModelFile(out("m1.json"));
  EXPECT_EQ(m1.dim_names, (std::vector<std::string>{"x", "y", "z"}));
  EXPECT_EQ(m1.demonstrations.size(), 5u);

  r = run("generate " + out("m1.json") + " --out " + out("t1.csv") + " --dt 0.01 --velocity");
  ASSERT_EQ(r.code, 0) << r.output;
  std::string header = readFile(out("t1.csv")).substr(0, 20);
  EXPECT_EQ(header.substr(0, header.find('\n')), "t,x,y,z,dx,dy,dz");
  r = run("generate " + out("m1.json") + " --out " + out("t1.csv") + " --method paper");
  ASSERT_EQ(r.code, 0) << r.output;
  r = run("generate " + out("m1.json") + " --out " + out("t2.csv") + " --method nonsense");
  EXPECT_NE(r.code, 0);
  EXPECT_FALSE(fs::exists(out("t2.csv")));
  r = run("generate " + out("m1.json") + " --out " + out("t1.csv"));
  ASSERT_EQ(r.code, 0) << r.output;

  // A corrected execution: the generated trajectory pushed 5 cm along y after 1.5 s.
  Demonstration gen = readDemonstrationCsv(out("t1.csv"));
  for (Eigen::Index k = 0; k < gen.t.size(); ++k) {
    const double u = std::clamp((gen.t(k) - 1.5) / 1.0, 0.0, 1.0);
    gen.position(1, k) += 0.05 * u * u * (3.0 - 2.0 * u);
  }
  writeFileAtomically(out("corrected.csv"),
                      formatTrajectoryCsv(gen.t, gen.position, gen.dim_names));
  r = run("refine " + out("m1.json") + " " + out("corrected.csv") +
          " --eta 0.5 --correction-start 1.5 --out " + out("m2.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const PrimitiveModel m2 = readModelFile(out("m2.json"));
  EXPECT_EQ(m2.version, 2);
  ASSERT_TRUE(m2.reference.has_value());
  const Eigen::Index last = m2.reference->position.cols() - 1;
  EXPECT_NEAR(m2.reference->position(1, last) - gen.position(1, last), -0.025, 0.01);

  EXPECT_NE(r.output.find("correction start 1.500 s (given)"), std::string::npos) << r.output;

  // --raw without --correction-start: the start is found (the push of 5 cm along y over 1 s
  // from 1.5 s exceeds 1 mm after 1.58 s), no reference is stored (the refined model's own
  // generation is the reference), the motion before the push stays within 2 mm (the raw path's
  // goal) and the end moves by eta of the push +- 20 %.
  r = run("refine " + out("m1.json") + " " + out("corrected.csv") + " --eta 0.5 --raw --out " +
          out("m2raw.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("with eta 0.5 (raw), correction start 1.580 s (detected)"),
            std::string::npos)
      << r.output;
  const PrimitiveModel raw = readModelFile(out("m2raw.json"));
  EXPECT_FALSE(raw.reference.has_value());
  EXPECT_NEAR(raw.correction_start, 1.58, 1e-9);
  GenerationRequest request;
  request.num_samples = static_cast<int>(gen.t.size());
  request.duration = gen.t(gen.t.size() - 1);
  const Trajectory executed = m1.trajectory(request), refined = raw.trajectory(request);
  for (Eigen::Index k = 0; k < gen.t.size() && gen.t(k) < 1.5; ++k) {
    EXPECT_LT((refined.position.col(k) - executed.position.col(k)).norm(), 2e-3) << "t " << gen.t(k);
  }
  EXPECT_NEAR(refined.position(1, last) - executed.position(1, last), 0.025, 0.005);

  r = run("refine " + out("m1.json") + " " + out("corrected.csv") + " --eta 2 --out " +
          out("m3.json"));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("eta = 2"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out("m3.json")));
  r = run("refine " + out("m1.json") + " " + data("twodims.csv") + " --out " + out("m3.json"));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("dimensions differ"), std::string::npos) << r.output;

  r = run("info " + out("m2.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("primitive ee version 2 (refine)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("states 7, mixtures 1, dimensions 3"), std::string::npos);
  EXPECT_NE(r.output.find("log-likelihood"), std::string::npos);

  r = run("evaluate " + out("m1.json") + goodDemos());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("phase-gmr"), std::string::npos) << r.output;

  // Determinism: fitting again gives a byte-identical file.
  ASSERT_EQ(run("fit --states 7 --mixtures 1 --name ee --out " + out("again.json") + goodDemos()).code, 0);
  EXPECT_EQ(readFile(out("again.json")), readFile(out("m1.json")));
}

}  // namespace
}  // namespace kitt::learner
