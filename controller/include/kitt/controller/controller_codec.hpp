#pragma once
/// @file
/// The controller's messages at the LCM edge: TEACH_COMMAND and PRIMITIVE into the core's plain
/// structs (with validation), finished demonstrations into DEMONSTRATION. Part of
/// kitt_controller_node: the core (controller.hpp, tasks.hpp) never sees an LCM type.
///
/// RT-safe: no (strings and vectors are built); these run between steps. Except
/// encodeDemonstration() into a message prepared by reserveDemonstration().

#include <string>
#include <vector>

#include "kitt/controller/controller.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/teach_command_t.hpp"

namespace kitt::codec {

/// Fill @p out from @p msg. False when param_names or param_values hold fewer than num_params
/// entries (a negative num_params counts as 0); @p out is then unspecified.
bool decodeTeachCommand(const kitt::teach_command_t& msg, controller::TeachCommand& out);

/// Validate @p msg for @p model and fill @p out. False when it is malformed: dim != 3, fewer
/// than 2 samples, sizes that disagree with the counts, non-finite values, sample_period <= 0,
/// a link that is not in the chain; @p out is then unspecified. "ee" is the flange (tip link
/// origin); another name is the URDF link whose point point_in_link (link frame, m) moves.
bool decodePrimitive(const kitt::primitive_t& msg, const core::KinematicModel& model,
                     controller::PrimitiveTrajectory& out);

/// Fill @p msg from @p demo (id "<primitive>-<utime>", source "kitt-controller", dims x y z,
/// t_k = k sample_period). The arrays t and position only grow: they may stay longer than
/// num_samples (LCM encodes num_samples of them). Allocation-free when @p msg was prepared by
/// reserveDemonstration() for at least demo.count samples (RT-safe then).
void encodeDemonstration(const controller::DemonstrationView& demo, kitt::demonstration_t& msg);

/// Give @p msg room for @p samples samples and for the id and primitive of any link of @p model,
/// so that encodeDemonstration() into it allocates nothing; @p msg then encodes to the largest
/// size (getEncodedSize) such a demonstration takes. Not RT-safe.
void reserveDemonstration(const core::KinematicModel& model, size_t samples,
                          kitt::demonstration_t& msg);

}  // namespace kitt::codec

namespace kitt::controller {

/// decodeTeachCommand + Controller::applyCommand; a command that does not decode is counted and
/// answered kBadParam (SET_PARAMS) or kRejected. @p reason as in controller::applyCommand.
CommandResult applyCommand(Controller& controller, const kitt::teach_command_t& msg,
                           std::string* reason = nullptr);

/// decodePrimitive + Controller::setPrimitive; a primitive that does not decode is counted.
bool setPrimitive(Controller& controller, const kitt::primitive_t& msg);

/// The pending demonstrations, encoded (appends to @p out), then cleared. Not RT-safe.
void takeDemonstrations(Controller& controller, std::vector<kitt::demonstration_t>& out);

}  // namespace kitt::controller
