#pragma once
// Mode transitions shared by the step (controller.cpp) and the command intake (commands.cpp).

#include "kitt/controller/controller.hpp"

namespace kitt::controller::detail {

void enterIdle(ControllerState& s);
/// Start an execution of s.exec_ee: the approach segment, or the run when already at its start.
void enterExecuteStart(const ControllerParams& p, ControllerState& s);
/// Begin a tare (when tare_time > 0): the arm holds where it is commanded until it completes.
void beginTare(const ControllerParams& p, ControllerState& s);
/// The gripper's wanted state (closed: holding the part); counts changes.
void setGripper(ControllerState& s, bool closed);
/// Fix the orientation to hold at the commanded flange orientation.
void holdOrientation(ControllerState& s);

}  // namespace kitt::controller::detail
