#include "kitt/codec/codec.hpp"

#include <climits>
#include <cmath>
#include <vector>

namespace kitt::codec {

namespace {

bool sized(const std::vector<double>& v, int n) { return static_cast<int>(v.size()) == n; }

bool allFinite(const std::vector<double>& v) {
  for (double x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

bool noInf(const std::vector<double>& v) {
  for (double x : v) {
    if (std::isinf(x)) return false;
  }
  return true;
}

void copyTo(const std::vector<double>& from, core::JointVector& to) {
  to.resize(static_cast<Eigen::Index>(from.size()));
  for (size_t i = 0; i < from.size(); ++i) to(static_cast<Eigen::Index>(i)) = from[i];
}

// Wire layout after the 8-byte fingerprint: int64 utime, int32 count, then the arrays.
constexpr size_t kFingerprintAndTime = 16;

int64_t bigEndianInt32(const uint8_t* p) {
  const uint32_t v = (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) |
                     uint32_t{p[3]};
  return static_cast<int32_t>(v);
}

// A count of @p element_bytes elements at @p at that the bytes can hold after it; -1 otherwise.
int64_t countAt(const uint8_t* b, size_t size, size_t at, int64_t element_bytes, int arrays) {
  if (at + 4 > size) return -1;
  const int64_t n = bigEndianInt32(b + at);
  if (n < 0 || n * element_bytes * arrays > static_cast<int64_t>(size - at - 4)) return -1;
  return n;
}

void copyTo(const core::JointVector& from, std::vector<double>& to) {
  to.resize(static_cast<size_t>(from.size()));
  for (Eigen::Index i = 0; i < from.size(); ++i) to[static_cast<size_t>(i)] = from(i);
}

}  // namespace

DecodeStatus decodeStatus(const kitt::lwr_status_t& msg, int num_joints, core::RobotStatus& out) {
  if (msg.num_joints != num_joints || num_joints > core::kMaxJoints) {
    return DecodeStatus::kWrongJointCount;
  }
  const int n = num_joints;
  if (!sized(msg.joint_position_measured, n) || !sized(msg.joint_velocity_estimated, n) ||
      !sized(msg.joint_position_commanded, n) || !sized(msg.joint_position_ipo, n) ||
      !sized(msg.joint_torque_measured, n) || !sized(msg.joint_torque_commanded, n) ||
      !sized(msg.joint_torque_external, n)) {
    return DecodeStatus::kSizeMismatch;
  }
  if (!allFinite(msg.joint_position_measured) || !allFinite(msg.joint_velocity_estimated) ||
      !allFinite(msg.joint_position_commanded) || !noInf(msg.joint_position_ipo) ||
      !allFinite(msg.joint_torque_measured) || !allFinite(msg.joint_torque_commanded) ||
      !allFinite(msg.joint_torque_external)) {
    return DecodeStatus::kNonFinite;
  }
  if (msg.utime < 0) return DecodeStatus::kBadTime;
  out.utime = msg.utime;
  copyTo(msg.joint_position_measured, out.q);
  copyTo(msg.joint_velocity_estimated, out.qd);
  copyTo(msg.joint_position_commanded, out.q_cmd);
  copyTo(msg.joint_position_ipo, out.q_ipo);
  copyTo(msg.joint_torque_measured, out.tau);
  copyTo(msg.joint_torque_commanded, out.tau_cmd);
  copyTo(msg.joint_torque_external, out.tau_ext);
  return DecodeStatus::kOk;
}

void encodeStatus(const core::RobotStatus& status, kitt::lwr_status_t& msg) {
  msg.utime = status.utime;
  msg.num_joints = status.numJoints();
  copyTo(status.q, msg.joint_position_measured);
  copyTo(status.qd, msg.joint_velocity_estimated);
  copyTo(status.q_cmd, msg.joint_position_commanded);
  copyTo(status.q_ipo, msg.joint_position_ipo);
  copyTo(status.tau, msg.joint_torque_measured);
  copyTo(status.tau_cmd, msg.joint_torque_commanded);
  copyTo(status.tau_ext, msg.joint_torque_external);
}

DecodeStatus decodeCommand(const kitt::lwr_command_t& msg, int num_joints,
                           core::JointCommand& out) {
  if (num_joints > core::kMaxJoints) return DecodeStatus::kWrongJointCount;
  if ((msg.num_joints != num_joints && msg.num_joints != 0) ||
      (msg.num_torques != num_joints && msg.num_torques != 0)) {
    return DecodeStatus::kWrongJointCount;
  }
  if (!sized(msg.joint_position, msg.num_joints) || !sized(msg.joint_torque, msg.num_torques)) {
    return DecodeStatus::kSizeMismatch;
  }
  if (msg.num_joints == 0 && msg.num_torques == 0) return DecodeStatus::kNoContent;
  if (!allFinite(msg.joint_position) || !allFinite(msg.joint_torque)) {
    return DecodeStatus::kNonFinite;
  }
  if (msg.utime < 0) return DecodeStatus::kBadTime;
  out.utime = msg.utime;
  out.has_position = msg.num_joints > 0;
  out.has_torque = msg.num_torques > 0;
  out.resize(num_joints);
  if (out.has_position) copyTo(msg.joint_position, out.q);
  if (out.has_torque) copyTo(msg.joint_torque, out.tau);
  return DecodeStatus::kOk;
}

void encodeCommand(const core::JointCommand& command, kitt::lwr_command_t& msg) {
  msg.utime = command.utime;
  if (command.has_position) {
    copyTo(command.q, msg.joint_position);
  } else {
    msg.joint_position.clear();
  }
  if (command.has_torque) {
    copyTo(command.tau, msg.joint_torque);
  } else {
    msg.joint_torque.clear();
  }
  msg.num_joints = static_cast<int32_t>(msg.joint_position.size());
  msg.num_torques = static_cast<int32_t>(msg.joint_torque.size());
}

bool decodeStatusBytes(const void* data, size_t size, kitt::lwr_status_t& msg) {
  if (data == nullptr || size > INT_MAX) return false;
  const auto* b = static_cast<const uint8_t*>(data);
  if (countAt(b, size, kFingerprintAndTime, 8, 7) < 0) return false;
  for (auto* v : {&msg.joint_position_measured, &msg.joint_velocity_estimated,
                  &msg.joint_position_commanded, &msg.joint_position_ipo,
                  &msg.joint_torque_measured, &msg.joint_torque_commanded,
                  &msg.joint_torque_external}) {
    v->clear();
  }
  try {
    return msg.decode(data, 0, static_cast<int>(size)) >= 0;
  } catch (...) {
    return false;
  }
}

namespace {

// Big-endian int64 at b[at], as LCM encodes it.
int64_t int64At(const uint8_t* b, size_t at) {
  uint64_t v = 0;
  for (size_t i = at; i < at + 8; ++i) v = (v << 8) | b[i];
  return static_cast<int64_t>(v);
}

bool utimeOf(const void* data, size_t size, int64_t fingerprint, int64_t& utime) {
  if (data == nullptr || size < kFingerprintAndTime) return false;
  const auto* b = static_cast<const uint8_t*>(data);
  if (int64At(b, 0) != fingerprint) return false;
  utime = int64At(b, 8);
  return true;
}

}  // namespace

bool statusUtime(const void* data, size_t size, int64_t& utime) {
  return utimeOf(data, size, kitt::lwr_status_t::getHash(), utime);
}

bool commandUtime(const void* data, size_t size, int64_t& utime) {
  return utimeOf(data, size, kitt::lwr_command_t::getHash(), utime);
}

bool decodeCommandBytes(const void* data, size_t size, kitt::lwr_command_t& msg) {
  if (data == nullptr || size > INT_MAX) return false;
  const auto* b = static_cast<const uint8_t*>(data);
  const int64_t n = countAt(b, size, kFingerprintAndTime, 8, 1);
  if (n < 0) return false;
  if (countAt(b, size, kFingerprintAndTime + 4 + static_cast<size_t>(8 * n), 8, 1) < 0) {
    return false;
  }
  msg.joint_position.clear();
  msg.joint_torque.clear();
  try {
    return msg.decode(data, 0, static_cast<int>(size)) >= 0;
  } catch (...) {
    return false;
  }
}

}  // namespace kitt::codec
