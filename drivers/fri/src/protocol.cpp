#include "kitt/fri/protocol.hpp"

#include <cmath>
#include <cstring>

namespace kitt::fri {

namespace {

// The sample times are float32 seconds; 1 ms is not exactly representable, so accept a small
// relative tolerance around the allowed range.
constexpr double kSampleTimeTolerance = 1e-6;

bool finite(const float* values, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(values[i])) return false;
  }
  return true;
}

// Checks @p bytes bytes of floats starting at @p first (copied out, so no aliasing questions).
bool floatsFinite(const void* first, std::size_t bytes) {
  float values[kMsrSize / sizeof(float)];
  std::memcpy(values, first, bytes);
  return finite(values, static_cast<int>(bytes / sizeof(float)));
}

bool sampleTimeOk(float t) {
  return std::isfinite(t) && static_cast<double>(t) >= kMinCycle - kSampleTimeTolerance &&
         static_cast<double>(t) <= kMaxCycle + kSampleTimeTolerance;
}

bool krlFinite(const KrlData& krl) { return finite(krl.real_data, kUserSize); }

}  // namespace

const char* toString(DecodeError error) {
  switch (error) {
    case DecodeError::kOk: return "ok";
    case DecodeError::kTooShort: return "too_short";
    case DecodeError::kTooLong: return "too_long";
    case DecodeError::kWrongDatagramId: return "wrong_datagram_id";
    case DecodeError::kWrongPacketSize: return "wrong_packet_size";
    case DecodeError::kBadState: return "bad_state";
    case DecodeError::kBadQuality: return "bad_quality";
    case DecodeError::kBadControl: return "bad_control";
    case DecodeError::kBadSampleTime: return "bad_sample_time";
    case DecodeError::kNonFinite: return "non_finite";
  }
  return "unknown";
}

DecodeError decodeMeasurement(std::span<const uint8_t> bytes, MsrData& out) {
  if (bytes.size() < kMsrSize) return DecodeError::kTooShort;
  if (bytes.size() > kMsrSize) return DecodeError::kTooLong;
  // Decode into a local first so that a rejected datagram leaves `out` untouched.
  MsrData msr;
  std::memcpy(&msr, bytes.data(), kMsrSize);
  if (msr.head.datagram_id != kMsrDatagramId) return DecodeError::kWrongDatagramId;
  if (msr.head.packet_size != kMsrSize) return DecodeError::kWrongPacketSize;
  if (toState(msr.intf.state) == State::kInvalid) return DecodeError::kBadState;
  if (toQuality(msr.intf.quality) == Quality::kInvalid) return DecodeError::kBadQuality;
  if (msr.robot.control > static_cast<uint16_t>(Control::kJointImpedance)) {
    return DecodeError::kBadControl;
  }
  if (!krlFinite(msr.krl) || !std::isfinite(msr.intf.timestamp) ||
      !std::isfinite(msr.intf.safety_limits) || !std::isfinite(msr.intf.desired_msr_sample_time) ||
      !std::isfinite(msr.intf.desired_cmd_sample_time) || !std::isfinite(msr.intf.stat.answer_rate) || !std::isfinite(msr.intf.stat.latency) ||
      !std::isfinite(msr.intf.stat.jitter) || !std::isfinite(msr.intf.stat.miss_rate) ||
      !finite(msr.robot.temperature, kNumJoints) || !floatsFinite(&msr.data, sizeof(RobotData))) {
    return DecodeError::kNonFinite;
  }
  // A sample time outside 1..100 ms cannot come from friOpen; checked after finiteness so that
  // a NaN is reported as non-finite.
  if (!sampleTimeOk(msr.intf.desired_msr_sample_time) ||
      !sampleTimeOk(msr.intf.desired_cmd_sample_time)) {
    return DecodeError::kBadSampleTime;
  }
  out = msr;
  return DecodeError::kOk;
}

DecodeError decodeCommand(std::span<const uint8_t> bytes, CmdData& out) {
  if (bytes.size() < kCmdSize) return DecodeError::kTooShort;
  if (bytes.size() > kCmdSize) return DecodeError::kTooLong;
  CmdData cmd;
  std::memcpy(&cmd, bytes.data(), kCmdSize);
  if (cmd.head.datagram_id != kCmdDatagramId) return DecodeError::kWrongDatagramId;
  if (cmd.head.packet_size != kCmdSize) return DecodeError::kWrongPacketSize;
  // cmd_flags is the only non-float field of the command block.
  if (!krlFinite(cmd.krl) ||
      !floatsFinite(reinterpret_cast<const unsigned char*>(&cmd.cmd) + offsetof(RobotCommand, jnt_pos),
                    sizeof(RobotCommand) - offsetof(RobotCommand, jnt_pos))) {
    return DecodeError::kNonFinite;
  }
  out = cmd;
  return DecodeError::kOk;
}

void encodeMeasurement(const MsrData& msr, std::span<uint8_t, kMsrSize> out) {
  std::memcpy(out.data(), &msr, kMsrSize);
}

void encodeCommand(const CmdData& cmd, std::span<uint8_t, kCmdSize> out) {
  std::memcpy(out.data(), &cmd, kCmdSize);
}

void stampMeasurementHeader(MsrData& msr, uint16_t send_seq, uint16_t refl_seq) {
  msr.head.send_seq_count = send_seq;
  msr.head.refl_seq_count = refl_seq;
  msr.head.packet_size = static_cast<uint16_t>(kMsrSize);
  msr.head.datagram_id = kMsrDatagramId;
}

void stampCommandHeader(CmdData& cmd, uint16_t send_seq, uint16_t refl_seq) {
  cmd.head.send_seq_count = send_seq;
  cmd.head.refl_seq_count = refl_seq;
  cmd.head.packet_size = static_cast<uint16_t>(kCmdSize);
  cmd.head.datagram_id = kCmdDatagramId;
}

State toState(uint16_t wire) {
  switch (wire) {
    case 0: return State::kOff;
    case 1: return State::kMon;
    case 2: return State::kCmd;
    default: return State::kInvalid;
  }
}

Quality toQuality(uint16_t wire) {
  switch (wire) {
    case 0: return Quality::kUnacceptable;
    case 1: return Quality::kBad;
    case 2: return Quality::kOk;
    case 3: return Quality::kPerfect;
    default: return Quality::kInvalid;
  }
}

Control toControl(uint16_t wire) {
  switch (wire) {
    case 1: return Control::kPosition;
    case 2: return Control::kCartImpedance;
    case 3: return Control::kJointImpedance;
    default: return Control::kOther;
  }
}

const char* toString(State state) {
  switch (state) {
    case State::kInvalid: return "INVALID";
    case State::kOff: return "OFF";
    case State::kMon: return "MON";
    case State::kCmd: return "CMD";
  }
  return "?";
}

const char* toString(Quality quality) {
  switch (quality) {
    case Quality::kInvalid: return "INVALID";
    case Quality::kUnacceptable: return "UNACCEPTABLE";
    case Quality::kBad: return "BAD";
    case Quality::kOk: return "OK";
    case Quality::kPerfect: return "PERFECT";
  }
  return "?";
}

int sequenceDistance(uint16_t from, uint16_t to) {
  const int d = (static_cast<int>(to) - static_cast<int>(from)) & 0xFFFF;
  return d >= 0x8000 ? d - 0x10000 : d;
}

bool krlBool(const KrlData& krl, int krl_index) {
  if (krl_index < 1 || krl_index > kUserSize) return false;
  return ((krl.bool_data >> (krl_index - 1)) & 1u) != 0;
}

void setKrlBool(KrlData& krl, int krl_index, bool value) {
  if (krl_index < 1 || krl_index > kUserSize) return;
  const auto bit = static_cast<uint16_t>(1u << (krl_index - 1));
  krl.bool_data = static_cast<uint16_t>(value ? (krl.bool_data | bit) : (krl.bool_data & ~bit));
}

}  // namespace kitt::fri
