#pragma once
/// @file
/// Conversion between kitt's LCM messages and the core structs, with validation. Decoders never
/// throw: they return a DecodeStatus, and on anything but kOk leave the output untouched, so the
/// caller can take its safe action (hold) and count the rejection.
///
/// RT-safe: yes, when the message vectors already have their size (encoders resize the message
/// vectors; a resize to the same size does not allocate).

#include <cstddef>
#include <cstdint>

#include "kitt/core/robot_state.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_status_t.hpp"

namespace kitt::codec {

/// Outcome of validating a decoded message (kitt/core/robot_state.hpp).
using DecodeStatus = core::DecodeStatus;
using core::toString;

/// Validate @p msg for a robot with @p num_joints joints and fill @p out.
/// Accepts NaN in joint_position_ipo only (sources without an interpolator publish NaN there).
DecodeStatus decodeStatus(const kitt::lwr_status_t& msg, int num_joints, core::RobotStatus& out);

/// Fill @p msg from @p status (num_joints = status.numJoints()).
void encodeStatus(const core::RobotStatus& status, kitt::lwr_status_t& msg);

/// Validate @p msg for a robot with @p num_joints joints and fill @p out. A command carries
/// positions (num_joints = n), torques (num_torques = n), or both; each count is n or 0.
DecodeStatus decodeCommand(const kitt::lwr_command_t& msg, int num_joints,
                           core::JointCommand& out);

/// Fill @p msg from @p command (an array is empty when its has_* flag is false).
void encodeCommand(const core::JointCommand& command, kitt::lwr_command_t& msg);

/// Decode LWR_STATUS bytes from the network (LCM fingerprint included) into @p msg, which may be a
/// long-lived message: its vectors keep their capacity. Returns false when the bytes are not an
/// lwr_status_t. Never throws. Counts that are negative or larger than the bytes are rejected
/// before any resize (lcm-gen 1.3.1's msg.decode() resized first and threw or allocated
/// gigabytes; kitt's build now adds that check to it, cmake/KittLcmGuard.cmake), and an array
/// announced empty is emptied (decode() keeps the previous message's elements).
/// RT-safe: yes, when the vectors already have the capacity of a valid message.
bool decodeStatusBytes(const void* data, size_t size, kitt::lwr_status_t& msg);

/// The same for LWR_COMMAND bytes (num_joints positions, then num_torques torques).
bool decodeCommandBytes(const void* data, size_t size, kitt::lwr_command_t& msg);

/// The utime (µs) of encoded LWR_STATUS / LWR_COMMAND bytes without decoding their arrays: false
/// when the bytes are too short or carry another type's fingerprint. For processes that only
/// take the robot's clock from the bus (learner, session driver, logger).
/// RT-safe: yes.
bool statusUtime(const void* data, size_t size, int64_t& utime);
bool commandUtime(const void* data, size_t size, int64_t& utime);

}  // namespace kitt::codec
