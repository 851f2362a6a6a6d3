// kitt_controller_core reaches no LCM header: this file includes every public header of the core
// and is built against kitt::controller_core alone (tests/unit/controller/CMakeLists.txt). The
// generated message headers are on no include path of the core, and no header of the core pulls
// in LCM's own (their include guards would be defined). A compile failure here means an LCM
// dependency crept into the core; the step still runs without the node.

#include <gtest/gtest.h>

#include "kitt/controller/controller.hpp"
#include "kitt/controller/force_estimation.hpp"
#include "kitt/controller/params.hpp"
#include "kitt/controller/prioritized_ik.hpp"
#include "kitt/controller/reference.hpp"
#include "kitt/controller/tasks.hpp"
#include "kitt/controller/ttc.hpp"
#include "kitt/test/paths.hpp"

#if __has_include("kitt/lwr_status_t.hpp") || __has_include("kitt/teach_command_t.hpp")
#error "the LCM message headers are reachable from kitt_controller_core"
#endif
#if defined(__lcm_cpp_hpp__) || defined(_LCM_LIB_INLINE_H) || \
    defined(__lightweight_comunications_h__)
#error "an LCM header was included through kitt_controller_core"
#endif

namespace kitt::controller {
namespace {

TEST(ControllerCore, StepsWithoutTheNode) {
  const core::KinematicModel model =
      core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  const ControllerParams params = defaultParams(7);
  ControllerState state(model, params);
  core::RobotStatus status;
  status.resize(7);
  status.q << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
  status.utime = 1000;
  ControllerOutput out;
  out.command.resize(7);
  EXPECT_EQ(step(params, ControllerInput{&status, status.utime}, state, out), StepStatus::kOk);
  EXPECT_EQ(out.command.utime, 1000);
  EXPECT_EQ(out.command.q, status.q);
  EXPECT_EQ(step(params, ControllerInput{nullptr, 2000}, state, out), StepStatus::kHeld);
  EXPECT_EQ(out.command.utime, 2000);
  EXPECT_EQ(state.counters.rejected_inputs, 1);
}

}  // namespace
}  // namespace kitt::controller
