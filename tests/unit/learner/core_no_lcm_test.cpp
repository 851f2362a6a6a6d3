// kitt_learner_core reaches no LCM header: this file includes every public header of the core
// and is built against kitt::learner_core alone (tests/unit/learner/CMakeLists.txt). A compile
// failure here means an LCM dependency crept into the core (cmake/KittLayers.cmake checks the
// link closure; this checks the include paths).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "kitt/learner/demonstration.hpp"
#include "kitt/learner/generation.hpp"
#include "kitt/learner/hmm.hpp"
#include "kitt/learner/model_file.hpp"
#include "kitt/learner/refinement.hpp"
#include "kitt/learner/store.hpp"

#if __has_include("kitt/primitive_t.hpp") || __has_include("kitt/demonstration_t.hpp")
#error "the LCM message headers are reachable from kitt_learner_core"
#endif
#if defined(__lcm_cpp_hpp__) || defined(_LCM_LIB_INLINE_H) || \
    defined(__lightweight_comunications_h__)
#error "an LCM header was included through kitt_learner_core"
#endif

namespace kitt::learner {
namespace {

// A fit and a generation run without the node: three straight lines (with a 1 mm ripple) from
// the origin to (0.1, 0.2, 0.3) m give back a reference that ends at that point.
TEST(LearnerCore, FitsAndGeneratesWithoutTheNode) {
  std::vector<Sequence> demos;
  for (int d = 0; d < 3; ++d) {
    const int n = 100 + 10 * d;
    Sequence s;
    s.t.resize(n);
    s.x.resize(3, n);
    for (int k = 0; k < n; ++k) {
      const double u = static_cast<double>(k) / (n - 1);
      s.t(k) = 0.01 * k;
      s.x.col(k) = u * Eigen::Vector3d(0.1, 0.2, 0.3) +
                   1e-3 * std::sin(7.0 * k + d) * Eigen::Vector3d::Ones();
    }
    demos.push_back(s);
  }
  HmmConfig config;
  config.num_states = 4;
  config.end_in_last_state = true;
  const HmmModel model = fit(config, demos);
  EXPECT_EQ(checkModel(model), "");
  const Trajectory ref = generate(model, GenerationRequest{});
  ASSERT_GT(ref.position.cols(), 1);
  const double end_error =
      (ref.position.col(ref.position.cols() - 1) - Eigen::Vector3d(0.1, 0.2, 0.3)).norm();
  std::printf("end of the generated reference: %.3g m from the demonstrations' end\n", end_error);
  EXPECT_LT(end_error, 2.5e-4);  // measured 0.12 mm
}

}  // namespace
}  // namespace kitt::learner
