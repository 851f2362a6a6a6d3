// kitt_sim_core reaches no LCM header: this file includes every public header of the core and is
// built against kitt::sim_core alone (tests/unit/sim/CMakeLists.txt). A compile failure here
// means an LCM dependency crept into the core (cmake/KittLayers.cmake checks the link closure;
// this checks the include paths).

#include <gtest/gtest.h>

#include <cstdio>

#include "kitt/core/kinematics.hpp"
#include "kitt/sim/fri_plant.hpp"
#include "kitt/sim/ode_arm.hpp"
#include "kitt/sim/scenario.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/test/paths.hpp"

#if __has_include("kitt/lwr_status_t.hpp") || __has_include("kitt/sim_push_t.hpp")
#error "the LCM message headers are reachable from kitt_sim_core"
#endif
#if defined(__lcm_cpp_hpp__) || defined(_LCM_LIB_INLINE_H) || \
    defined(__lightweight_comunications_h__)
#error "an LCM header was included through kitt_sim_core"
#endif

namespace kitt::sim {
namespace {

// The simulator steps without its node: one step advances the status by dt and the arm holds
// its start pose to rounding (no command: the driver holds the measured start).
TEST(SimCore, StepsWithoutTheNode) {
  const core::KinematicModel model =
      core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  core::JointVector q0(7);
  q0 << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
  Simulator sim(model, q0);
  EXPECT_EQ(sim.utime(), 0);
  SimInput in;
  for (int k = 0; k < 10; ++k) sim.step(in);
  EXPECT_EQ(sim.utime(), 10'000);
  EXPECT_TRUE(sim.output().healthy);
  const double drift = (sim.output().status.q - q0).cwiseAbs().maxCoeff();
  std::printf("largest joint drift after 10 steps without a command: %.3g rad\n", drift);
  EXPECT_LT(drift, 1e-12);  // measured 7e-15 rad: the hold servo keeps the pose to rounding
}

}  // namespace
}  // namespace kitt::sim
