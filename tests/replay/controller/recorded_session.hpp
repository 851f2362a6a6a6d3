#pragma once
// The controller's recorded-behaviour session (tests/data/replay/controller.lcmlog): kitt-sim
// and kitt-controller in lockstep on memq://, in-process, with the node handlers that run live:
// teach mode with a push on the flange (admittance), HOME, then an execution of a straight-line
// primitive with a push that makes the interaction task lead (TTC transitions), then STOP.
// Every message of the bus is logged; the replay test feeds the log's LWR_STATUS,
// TEACH_COMMAND and PRIMITIVE to a fresh ControllerNode and compares its LWR_COMMANDs with the
// logged ones. Robot: robots/lwr4plus.urdf (link_0 .. link_7), robots/controller.yaml.

#include <string>

namespace kitt::controller::replay {

/// Runs the session and writes its log to @p path. @throws core::ConfigError when the log
/// cannot be written.
void recordSession(const std::string& path);

}  // namespace kitt::controller::replay
