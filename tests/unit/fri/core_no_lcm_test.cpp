// kitt_fri_driver_core reaches no LCM header: this file includes every public header of the
// driver's core and is built against kitt::fri_driver_core alone (tests/unit/fri/CMakeLists.txt).
// A compile failure here means an LCM dependency crept into the core (cmake/KittLayers.cmake
// checks the link closure; this checks the include paths).

#include <gtest/gtest.h>

#include "kitt/core/kinematics.hpp"
#include "kitt/fri/conversions.hpp"
#include "kitt/fri/driver.hpp"
#include "kitt/fri/handshake.hpp"
#include "kitt/fri/protocol.hpp"
#include "kitt/test/paths.hpp"

#if __has_include("kitt/lwr_status_t.hpp") || __has_include("kitt/lwr_command_t.hpp")
#error "the LCM message headers are reachable from kitt_fri_driver_core"
#endif
#if defined(__lcm_cpp_hpp__) || defined(_LCM_LIB_INLINE_H) || \
    defined(__lightweight_comunications_h__)
#error "an LCM header was included through kitt_fri_driver_core"
#endif

namespace kitt::fri {
namespace {

// Command admission runs on the decoder's status without the message types: a command the
// decoder refused is rejected and counted, and a valid one before any session is guarded.
TEST(FriDriverCore, AdmitsCommandsWithoutTheNode) {
  const core::KinematicModel model =
      core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  const DriverParams params = DriverParams::fromModel(model);
  params.validate();
  DriverState state;
  core::JointCommand command;
  command.resize(7);
  command.utime = 1000;
  command.has_position = true;
  EXPECT_EQ(admitCommand(params, core::DecodeStatus::kNonFinite, command, state),
            Admission::kRejected);
  EXPECT_EQ(state.counters.commands_rejected, 1);
  EXPECT_EQ(admitCommand(params, core::DecodeStatus::kOk, command, state), Admission::kGuarded);
  EXPECT_EQ(state.counters.commands_guarded, 1);
  EXPECT_EQ(state.counters.commands_received, 2);
}

}  // namespace
}  // namespace kitt::fri
