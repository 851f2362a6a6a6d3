#pragma once
/// @file
/// Every LCM channel name of kitt, in one place. Names carry no regex metacharacters (LCM
/// subscriptions are anchored GLib regexes).

namespace kitt::channels {

/// kitt::lwr_status_t, 1 kHz, sim or fri -> controller, logger.
inline constexpr const char* kLwrStatus = "LWR_STATUS";
/// kitt::lwr_command_t, one per status, controller -> sim or fri.
inline constexpr const char* kLwrCommand = "LWR_COMMAND";
/// kitt::lwr_impedance_command_t, one per status in joint impedance, controller -> fri.
inline constexpr const char* kLwrImpedanceCommand = "LWR_IMPEDANCE_COMMAND";
/// kitt::lwr_fri_state_t, 10-100 Hz, fri (sim emulates) -> spy, logger.
inline constexpr const char* kLwrFriState = "LWR_FRI_STATE";
/// kitt::sim_push_t, event, any -> sim.
inline constexpr const char* kSimPush = "SIM_PUSH";
/// kitt::sim_world_t, 10 Hz, sim -> reports, monitors.
inline constexpr const char* kSimWorld = "SIM_WORLD";
/// kitt::sim_gate_t, event, session driver -> sim (lockstep with --gate).
inline constexpr const char* kSimGate = "SIM_GATE";
/// kitt::sim_cue_t, event, session driver -> sim (arms scenario interactions with that cue).
inline constexpr const char* kSimCue = "SIM_CUE";
/// kitt::gripper_command_t, on change and at 10 Hz, controller -> sim or a gripper driver.
inline constexpr const char* kGripperCommand = "GRIPPER_COMMAND";
/// kitt::teach_command_t, event, tools/operator -> controller, learner.
inline constexpr const char* kTeachCommand = "TEACH_COMMAND";
/// kitt::teach_reply_t, event, controller, learner -> tools/operator (one per command).
inline constexpr const char* kTeachReply = "TEACH_REPLY";
/// kitt::ttc_status_t, 1 kHz or decimated, controller.
inline constexpr const char* kTtcStatus = "TTC_STATUS";
/// kitt::demonstration_t, event, controller -> learner.
inline constexpr const char* kDemonstration = "DEMONSTRATION";
/// kitt::primitive_t, event, learner -> controller.
inline constexpr const char* kPrimitive = "PRIMITIVE";
/// kitt::primitive_request_t, event, controller -> learner (republish the newest versions).
inline constexpr const char* kPrimitiveRequest = "PRIMITIVE_REQUEST";
/// kitt::learner_status_t, 1 Hz + events, learner.
inline constexpr const char* kLearnerStatus = "LEARNER_STATUS";

}  // namespace kitt::channels
