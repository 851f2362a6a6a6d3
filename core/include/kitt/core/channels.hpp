#pragma once
/// @file
/// Every LCM channel name of kitt, in one place. Names carry no regex metacharacters (LCM
/// subscriptions are anchored GLib regexes).

#include <string>
#include <utility>

#include "kitt/core/check.hpp"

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

/// The arm's channels, which every process takes from options (--status-channel,
/// --command-channel, --impedance-channel, --fri-state-channel; kitt/bus/channel_options.hpp),
/// so that kitt runs beside another driver: e.g. IIWA_STATUS / IIWA_COMMAND of Drake's
/// drake-iiwa-driver, whose lcmt_iiwa_status / lcmt_iiwa_command have lwr_status_t's and
/// lwr_command_t's fingerprints. Every other channel keeps its name.
struct ArmChannels {
  std::string status = kLwrStatus;
  std::string command = kLwrCommand;
  std::string impedance_command = kLwrImpedanceCommand;
  std::string fri_state = kLwrFriState;
};

/// A channel name usable as an LCM subscription (an anchored GLib regex): 1..63 characters of
/// A-Z a-z 0-9 _ - (LCM's own limit is 63).
inline bool validChannelName(const std::string& name) {
  if (name.empty() || name.size() > 63) return false;
  for (char c : name) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

/// @throws core::ConfigError "<who>: <option> = '<name>' is invalid: expected ..." for the first
/// invalid name, or when two of them are the same.
inline void validate(const ArmChannels& c, const std::string& who) {
  const std::pair<const char*, const std::string*> names[] = {
      {"--status-channel", &c.status},
      {"--command-channel", &c.command},
      {"--impedance-channel", &c.impedance_command},
      {"--fri-state-channel", &c.fri_state}};
  for (const auto& [option, name] : names) {
    if (!validChannelName(*name)) {
      throw core::ConfigError(who + ": " + option + " = '" + *name +
                              "' is invalid: expected 1..63 characters of A-Z a-z 0-9 _ -");
    }
  }
  for (size_t i = 0; i < 4; ++i) {
    for (size_t j = i + 1; j < 4; ++j) {
      if (*names[i].second == *names[j].second) {
        throw core::ConfigError(who + ": " + names[i].first + " and " + names[j].first +
                                " are both '" + *names[i].second + "': expected distinct names");
      }
    }
  }
}

}  // namespace kitt::channels
