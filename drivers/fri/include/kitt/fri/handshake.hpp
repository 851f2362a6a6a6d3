#pragma once
/// @file
/// kitt-fri's KRL handshake through the integer exchange slots, shared by the driver and the KRC
/// emulator (and mirrored by drivers/fri/krl/kitt_fri.src). The convention follows the Stanford
/// FRI Library's FRIControl.src, simplified:
///   $FRI_FRM_INT[15] (remote -> KRC) desired strategy: 10 joint position.
///   $FRI_FRM_INT[16] (remote -> KRC) request: 0 none, 10 friStart, 20 friStop, 30 friClose.
///   $FRI_TO_INT[16]  (KRC -> remote) KRL status: 10 monitor mode, 20 friStart done, 30 closed.
///   $FRI_TO_INT[15]  (KRC -> remote) strategy of the KRL program.
/// Slots are KRL indices (1..16); the C index is one less.

#include <cstdint>

namespace kitt::fri {

// KRL handshake slots (KRL indices 1..16) and codes; see the file comment.
inline constexpr int kKrlStrategySlot = 15;
inline constexpr int kKrlRequestSlot = 16;
inline constexpr int kKrlStatusSlot = 16;
inline constexpr int32_t kRequestNone = 0;
inline constexpr int32_t kRequestStart = 10;
inline constexpr int32_t kRequestStop = 20;
inline constexpr int32_t kRequestClose = 30;
inline constexpr int32_t kKrlStatusMonitor = 10;
inline constexpr int32_t kKrlStatusCommand = 20;
inline constexpr int32_t kKrlStatusClosed = 30;

/// Bit mask of the seven LWR drives in robot.power (and error/warning).
inline constexpr uint16_t kAllDrives = 0x7F;

}  // namespace kitt::fri
