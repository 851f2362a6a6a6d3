#pragma once
/// @file
/// The arm's channel options of every kitt process (kitt/core/channels.hpp, ArmChannels):
/// --status-channel, --command-channel, --impedance-channel, --fri-state-channel. Header-only
/// (CLI11), for the mains. RT-safe: no (setup only).

#include <CLI/CLI.hpp>

#include "kitt/core/channels.hpp"

namespace kitt::bus {

/// Adds the four options to @p app, writing into @p channels (defaults: kitt's names). Call
/// channels::validate() after parsing.
inline void addChannelOptions(CLI::App& app, channels::ArmChannels& channels) {
  app.add_option("--status-channel", channels.status,
                 "channel of the arm's status (lwr_status_t = Drake's lcmt_iiwa_status)")
      ->capture_default_str()
      ->group("Channels");
  app.add_option("--command-channel", channels.command,
                 "channel of the arm's joint command (lwr_command_t = Drake's lcmt_iiwa_command)")
      ->capture_default_str()
      ->group("Channels");
  app.add_option("--impedance-channel", channels.impedance_command,
                 "channel of the joint impedance command (lwr_impedance_command_t)")
      ->capture_default_str()
      ->group("Channels");
  app.add_option("--fri-state-channel", channels.fri_state,
                 "channel of the FRI link state (lwr_fri_state_t)")
      ->capture_default_str()
      ->group("Channels");
}

}  // namespace kitt::bus
