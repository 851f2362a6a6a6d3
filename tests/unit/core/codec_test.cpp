// Codec round trips and every rejection path.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "kitt/codec/codec.hpp"
#include "kitt/test/allocation_counter.hpp"

namespace kitt::codec {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

core::RobotStatus makeStatus() {
  core::RobotStatus s;
  s.resize(7);
  s.utime = 123456;
  for (int i = 0; i < 7; ++i) {
    s.q(i) = 0.1 * i;
    s.qd(i) = -0.01 * i;
    s.q_cmd(i) = 0.1 * i + 1e-4;
    s.q_ipo(i) = 0.1 * i - 1e-4;
    s.tau(i) = 10.0 + i;
    s.tau_cmd(i) = 0.5 * i;
    s.tau_ext(i) = -0.25 * i;
  }
  return s;
}

TEST(Codec, StatusRoundTripThroughTheWireFormat) {
  const core::RobotStatus in = makeStatus();
  kitt::lwr_status_t msg;
  encodeStatus(in, msg);
  std::vector<uint8_t> buffer(static_cast<size_t>(msg.getEncodedSize()));
  ASSERT_EQ(msg.encode(buffer.data(), 0, static_cast<int>(buffer.size())),
            static_cast<int>(buffer.size()));
  kitt::lwr_status_t wire;
  ASSERT_EQ(wire.decode(buffer.data(), 0, static_cast<int>(buffer.size())),
            static_cast<int>(buffer.size()));
  core::RobotStatus out;
  ASSERT_EQ(decodeStatus(wire, 7, out), DecodeStatus::kOk);
  EXPECT_EQ(out.utime, in.utime);
  EXPECT_EQ(out.q, in.q);
  EXPECT_EQ(out.qd, in.qd);
  EXPECT_EQ(out.q_cmd, in.q_cmd);
  EXPECT_EQ(out.q_ipo, in.q_ipo);
  EXPECT_EQ(out.tau, in.tau);
  EXPECT_EQ(out.tau_cmd, in.tau_cmd);
  EXPECT_EQ(out.tau_ext, in.tau_ext);
}

TEST(Codec, StatusRejections) {
  kitt::lwr_status_t good;
  encodeStatus(makeStatus(), good);
  core::RobotStatus out = makeStatus();
  out.utime = 42;

  kitt::lwr_status_t m = good;
  EXPECT_EQ(decodeStatus(m, 6, out), DecodeStatus::kWrongJointCount);
  m.num_joints = 8;
  EXPECT_EQ(decodeStatus(m, 8, out), DecodeStatus::kSizeMismatch);
  m = good;
  m.joint_torque_external.pop_back();
  EXPECT_EQ(decodeStatus(m, 7, out), DecodeStatus::kSizeMismatch);
  m = good;
  m.joint_position_measured[3] = kNaN;
  EXPECT_EQ(decodeStatus(m, 7, out), DecodeStatus::kNonFinite);
  m = good;
  m.joint_velocity_estimated[0] = kInf;
  EXPECT_EQ(decodeStatus(m, 7, out), DecodeStatus::kNonFinite);
  m = good;
  m.joint_position_ipo[2] = -kInf;
  EXPECT_EQ(decodeStatus(m, 7, out), DecodeStatus::kNonFinite);
  m = good;
  m.joint_torque_measured[6] = kNaN;
  EXPECT_EQ(decodeStatus(m, 7, out), DecodeStatus::kNonFinite);
  m = good;
  m.utime = -1;
  EXPECT_EQ(decodeStatus(m, 7, out), DecodeStatus::kBadTime);
  // Nothing was written by any rejected decode.
  EXPECT_EQ(out.utime, 42);

  // NaN in the interpolator positions means "not available" and is accepted.
  m = good;
  for (double& v : m.joint_position_ipo) v = kNaN;
  EXPECT_EQ(decodeStatus(m, 7, out), DecodeStatus::kOk);
  EXPECT_TRUE(std::isnan(out.q_ipo(0)));
}

TEST(Codec, CommandRoundTripsInBothModes) {
  core::JointCommand position;
  position.resize(7);
  position.utime = 99;
  position.has_position = true;
  for (int i = 0; i < 7; ++i) position.q(i) = 0.2 * i;
  kitt::lwr_command_t msg;
  encodeCommand(position, msg);
  EXPECT_EQ(msg.num_joints, 7);
  EXPECT_EQ(msg.num_torques, 0);
  core::JointCommand out;
  ASSERT_EQ(decodeCommand(msg, 7, out), DecodeStatus::kOk);
  EXPECT_TRUE(out.has_position);
  EXPECT_FALSE(out.has_torque);
  EXPECT_EQ(out.q, position.q);
  EXPECT_EQ(out.utime, 99);

  core::JointCommand torque;
  torque.resize(7);
  torque.has_torque = true;
  torque.tau.setConstant(1.5);
  encodeCommand(torque, msg);
  EXPECT_EQ(msg.num_joints, 0);
  EXPECT_EQ(msg.num_torques, 7);
  ASSERT_EQ(decodeCommand(msg, 7, out), DecodeStatus::kOk);
  EXPECT_FALSE(out.has_position);
  EXPECT_TRUE(out.has_torque);
  EXPECT_EQ(out.tau, torque.tau);
}

TEST(Codec, CommandRejections) {
  core::JointCommand c;
  c.resize(7);
  c.has_position = true;
  kitt::lwr_command_t good;
  encodeCommand(c, good);
  core::JointCommand out;

  kitt::lwr_command_t m = good;
  EXPECT_EQ(decodeCommand(m, 6, out), DecodeStatus::kWrongJointCount);
  m.num_torques = 3;
  EXPECT_EQ(decodeCommand(m, 7, out), DecodeStatus::kWrongJointCount);
  m = good;
  m.joint_position.resize(5);
  EXPECT_EQ(decodeCommand(m, 7, out), DecodeStatus::kSizeMismatch);
  m = good;
  m.joint_position[1] = kNaN;
  EXPECT_EQ(decodeCommand(m, 7, out), DecodeStatus::kNonFinite);
  m = good;
  m.joint_position[1] = -kInf;
  EXPECT_EQ(decodeCommand(m, 7, out), DecodeStatus::kNonFinite);
  m = good;
  m.num_joints = 0;
  m.joint_position.clear();
  EXPECT_EQ(decodeCommand(m, 7, out), DecodeStatus::kNoContent);
  m = good;
  m.utime = -5;
  EXPECT_EQ(decodeCommand(m, 7, out), DecodeStatus::kBadTime);
  EXPECT_STREQ(toString(DecodeStatus::kNonFinite), "non_finite");
}

TEST(Codec, DecodeAndEncodeDoNotAllocateOncePresized) {
  kitt::lwr_status_t msg;
  encodeStatus(makeStatus(), msg);
  core::RobotStatus out;
  kitt::lwr_command_t cmd_msg;
  core::JointCommand cmd;
  cmd.resize(7);
  cmd.has_position = true;
  encodeCommand(cmd, cmd_msg);
  test::AllocationCounter counter;
  for (int i = 0; i < 10; ++i) {
    ASSERT_EQ(decodeStatus(msg, 7, out), DecodeStatus::kOk);
    encodeStatus(out, msg);
    encodeCommand(cmd, cmd_msg);
    ASSERT_EQ(decodeCommand(cmd_msg, 7, cmd), DecodeStatus::kOk);
  }
  EXPECT_EQ(counter.allocations(), 0);
}

template <class Msg>
std::vector<uint8_t> wire(const Msg& m) {
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

void putInt32(std::vector<uint8_t>& b, size_t at, int32_t v) {
  const auto u = static_cast<uint32_t>(v);
  for (int i = 0; i < 4; ++i) b[at + static_cast<size_t>(i)] = static_cast<uint8_t>(u >> (24 - 8 * i));
}

// lcm-gen 1.3.1's decode() resized to an announced count before checking the bytes (a negative
// count threw out of the LCM handler: fuzz finding LCM-1); with the bounds checks of
// cmake/KittLcmGuard.cmake it fails instead. The byte decoders reject such counts first too, and
// never throw.
TEST(Codec, ByteDecodersRejectCorruptCountsBeforeResizing) {
  kitt::lwr_status_t status_msg;
  encodeStatus(makeStatus(), status_msg);
  const std::vector<uint8_t> status = wire(status_msg);
  kitt::lwr_status_t s;
  ASSERT_TRUE(decodeStatusBytes(status.data(), status.size(), s));
  EXPECT_EQ(wire(s), status);
  std::vector<uint8_t> bad = status;
  putInt32(bad, 16, -1);
  EXPECT_LT(kitt::lwr_status_t().decode(bad.data(), 0, static_cast<int>(bad.size())), 0);
  EXPECT_FALSE(decodeStatusBytes(bad.data(), bad.size(), s));
  putInt32(bad, 16, 1 << 28);  // 2 GB per array announced in a 412-byte message
  EXPECT_FALSE(decodeStatusBytes(bad.data(), bad.size(), s));
  EXPECT_FALSE(decodeStatusBytes(status.data(), status.size() - 1, s));
  EXPECT_FALSE(decodeStatusBytes(status.data(), 19, s));

  core::JointCommand c;
  c.resize(7);
  c.has_position = true;
  kitt::lwr_command_t command_msg;
  encodeCommand(c, command_msg);
  const std::vector<uint8_t> command = wire(command_msg);
  kitt::lwr_command_t m;
  ASSERT_TRUE(decodeCommandBytes(command.data(), command.size(), m));
  std::vector<uint8_t> bad_torques = command;
  putInt32(bad_torques, 20 + 8 * 7, -7);
  EXPECT_LT(kitt::lwr_command_t().decode(bad_torques.data(), 0,
                                         static_cast<int>(bad_torques.size())),
            0);
  EXPECT_FALSE(decodeCommandBytes(bad_torques.data(), bad_torques.size(), m));
  std::vector<uint8_t> bad_positions = command;
  putInt32(bad_positions, 16, 0x7fffffff);
  EXPECT_FALSE(decodeCommandBytes(bad_positions.data(), bad_positions.size(), m));
  EXPECT_FALSE(decodeCommandBytes(nullptr, 0, m));
}

// decode() leaves an array announced empty as the previous message had it, so a long-lived
// message that took a position command made the next torque-only command (the controller's
// impedance mode) a size mismatch, and back.
TEST(Codec, ByteDecodersEmptyArraysAnnouncedEmpty) {
  core::JointCommand position, torque, out;
  position.resize(7);
  position.has_position = true;
  torque.resize(7);
  torque.has_torque = true;
  torque.tau.setConstant(0.5);
  kitt::lwr_command_t pm, tm;
  encodeCommand(position, pm);
  encodeCommand(torque, tm);
  const std::vector<uint8_t> p = wire(pm), t = wire(tm);

  kitt::lwr_command_t reused;
  ASSERT_EQ(reused.decode(p.data(), 0, static_cast<int>(p.size())), static_cast<int>(p.size()));
  ASSERT_EQ(reused.decode(t.data(), 0, static_cast<int>(t.size())), static_cast<int>(t.size()));
  EXPECT_EQ(decodeCommand(reused, 7, out), DecodeStatus::kSizeMismatch);  // what decode() does

  kitt::lwr_command_t msg;
  for (const auto* bytes : {&p, &t, &p, &t}) {
    ASSERT_TRUE(decodeCommandBytes(bytes->data(), bytes->size(), msg));
    ASSERT_EQ(decodeCommand(msg, 7, out), DecodeStatus::kOk);
    EXPECT_EQ(out.has_torque, bytes == &t);
  }
  test::AllocationCounter counter;
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(decodeCommandBytes(p.data(), p.size(), msg));
  EXPECT_EQ(counter.allocations(), 0);
}

}  // namespace
}  // namespace kitt::codec
