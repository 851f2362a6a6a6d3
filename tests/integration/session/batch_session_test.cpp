// The batch scenario end to end, as `./kitt demo` runs it: five kinesthetic demonstrations in
// teach mode reach the learner, which fits 'ee'; the generated trajectory goes from the grasp
// position to the release position. Checked on the LCM log the session recorded.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "kitt/demonstration_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/test/paths.hpp"

namespace {

namespace fs = std::filesystem;

double distance(const std::vector<double>& a, const double (&b)[3]) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

TEST(SessionBatch, FiveDemonstrationsAndAFittedPrimitive) {
  ASSERT_EQ(::geteuid(), 0) << "the session test needs root for its private network namespace";
  const fs::path run = fs::temp_directory_path() / ("kitt_session_batch_" + std::to_string(::getpid()));
  fs::remove_all(run);
  // The test environment sets LCM_DEFAULT_URL=memq:// for in-process tests; the session's
  // processes need multicast (in their private namespace).
  const std::string cmd = kitt::test::binDir() +
                          "/kitt-session --netns --lcm-url 'udpm://239.255.76.67:7667?ttl=0' "
                          "--run-dir " +
                          run.string() + " " + kitt::test::sourcePath("scenarios/batch.yaml") +
                          " > " + (run.string() + ".out") + " 2>&1";
  const int rc = std::system(cmd.c_str());
  ASSERT_EQ(rc, 0) << "kitt-session failed; its output is in " << run.string() << ".out";

  lcm::LogFile log((run / "batch.lcmlog").string(), "r");
  ASSERT_TRUE(log.good());
  int demonstrations = 0;
  int bad = 0;
  kitt::primitive_t primitive;
  bool have_primitive = false;
  for (const lcm::LogEvent* ev = log.readNextEvent(); ev != nullptr; ev = log.readNextEvent()) {
    if (ev->channel == "DEMONSTRATION") {
      kitt::demonstration_t d;
      if (d.decode(ev->data, 0, ev->datalen) != ev->datalen) {
        ++bad;
        continue;
      }
      EXPECT_EQ(d.primitive, "ee");
      EXPECT_EQ(d.kind, kitt::demonstration_t::KIND_BATCH);
      EXPECT_GT(d.num_samples, 500);  // about 10 s at 10 ms
      ++demonstrations;
    } else if (ev->channel == "PRIMITIVE") {
      kitt::primitive_t p;
      if (p.decode(ev->data, 0, ev->datalen) != ev->datalen) {
        ++bad;
        continue;
      }
      if (p.name == "ee") {
        primitive = p;
        have_primitive = true;
      }
    }
  }
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(demonstrations, 5);
  ASSERT_TRUE(have_primitive);
  EXPECT_EQ(primitive.version, 1);
  EXPECT_EQ(primitive.num_states, 7);
  ASSERT_GT(primitive.num_samples, 100);
  // From the grasp position G to the release position p (scenarios/batch.yaml's task), within
  // 2 cm: the human pulls to within 1 cm, and GMR averages the five demonstrations.
  const double kGrasp[3] = {-0.45, -0.20, 0.05};
  const double kRelease[3] = {-0.60, 0.14, 0.027};
  EXPECT_LT(distance(primitive.position.front(), kGrasp), 0.02);
  EXPECT_LT(distance(primitive.position.back(), kRelease), 0.02);
  // Smooth: no step between samples above 2 cm (10 ms; the demonstrations move ~0.1 m/s).
  double max_step = 0.0;
  for (size_t k = 1; k < primitive.position.size(); ++k) {
    const double s[3] = {primitive.position[k - 1][0], primitive.position[k - 1][1],
                         primitive.position[k - 1][2]};
    max_step = std::max(max_step, distance(primitive.position[k], s));
  }
  EXPECT_LT(max_step, 0.02);
  RecordProperty("max_step_m", std::to_string(max_step));
  fs::remove_all(run);
  fs::remove(run.string() + ".out");
}

}  // namespace
