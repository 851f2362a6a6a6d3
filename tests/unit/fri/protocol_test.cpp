// FRI 1.x codec: sizes and offsets (checked at run time against bytes written independently of
// the structs), round trips, every rejection path, and the KUKA order conversions.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "kitt/fri/conversions.hpp"
#include "kitt/fri/protocol.hpp"
#include "kitt/test/allocation_counter.hpp"

namespace kitt::fri {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// Writers that place little-endian values at a byte offset, independent of the structs.
void putU16(std::vector<uint8_t>& b, size_t off, uint16_t v) {
  b[off] = static_cast<uint8_t>(v & 0xFF);
  b[off + 1] = static_cast<uint8_t>(v >> 8);
}
void putU32(std::vector<uint8_t>& b, size_t off, uint32_t v) {
  for (size_t i = 0; i < 4; ++i) b[off + i] = static_cast<uint8_t>((v >> (8 * i)) & 0xFF);
}
void putF32(std::vector<uint8_t>& b, size_t off, float v) {
  uint32_t u = 0;
  std::memcpy(&u, &v, 4);
  putU32(b, off, u);
}

// A valid measurement datagram built byte by byte from the fact sheet's offsets, with a
// distinct value in every float so that a wrong offset shows.
std::vector<uint8_t> handBuiltMeasurement() {
  std::vector<uint8_t> b(916, 0);
  putU16(b, 0, 4242);   // sendSeqCount
  putU16(b, 2, 17);     // reflSeqCount
  putU16(b, 4, 916);    // packetSize
  putU16(b, 6, 0x2006); // datagramId
  for (int i = 0; i < 16; ++i) putF32(b, 8 + 4 * static_cast<size_t>(i), 100.0f + static_cast<float>(i));
  for (int i = 0; i < 16; ++i) putU32(b, 72 + 4 * static_cast<size_t>(i), static_cast<uint32_t>(-3 - i));
  putU16(b, 136, 0x8001);
  putU16(b, 138, 0);
  putF32(b, 140, 12.5f);   // timestamp
  putU16(b, 144, 2);       // state CMD
  putU16(b, 146, 3);       // quality PERFECT
  putF32(b, 148, 0.002f);  // desiredMsrSampleTime
  putF32(b, 152, 0.004f);  // desiredCmdSampleTime
  putF32(b, 156, 0.75f);   // safetyLimits
  putF32(b, 160, 0.99f);   // answerRate
  putF32(b, 164, 0.0005f); // latency
  putF32(b, 168, 0.0001f); // jitter
  putF32(b, 172, 0.01f);   // missRate
  putU32(b, 176, 123456u); // missCounter
  putU16(b, 180, 0x7F);    // power
  putU16(b, 182, 3);       // control JNT_IMP
  putU16(b, 184, 0x04);    // error
  putU16(b, 186, 0x40);    // warning
  // Robot data: 175 floats from offset 188 (temperature) to 916; value = 1000 + float index.
  for (size_t off = 188; off < 916; off += 4) putF32(b, off, 1000.0f + static_cast<float>(off));
  return b;
}

MsrData validMeasurement() {
  MsrData m{};
  stampMeasurementHeader(m, 1, 0);
  m.intf.state = static_cast<uint16_t>(State::kMon);
  m.intf.quality = static_cast<uint16_t>(Quality::kPerfect);
  m.intf.desired_msr_sample_time = 0.001f;
  m.intf.desired_cmd_sample_time = 0.001f;
  m.intf.safety_limits = 1.0f;
  m.robot.control = static_cast<uint16_t>(Control::kPosition);
  for (int i = 0; i < kNumJoints; ++i) m.data.msr_jnt_pos[i] = 0.1f * static_cast<float>(i);
  return m;
}

std::vector<uint8_t> bytesOf(const MsrData& m) {
  std::vector<uint8_t> b(kMsrSize);
  encodeMeasurement(m, std::span<uint8_t, kMsrSize>(b.data(), kMsrSize));
  return b;
}

std::vector<uint8_t> bytesOf(const CmdData& c) {
  std::vector<uint8_t> b(kCmdSize);
  encodeCommand(c, std::span<uint8_t, kCmdSize>(b.data(), kCmdSize));
  return b;
}

TEST(FriProtocol, SizesMatchTheFactSheet) {
  EXPECT_EQ(sizeof(Header), 8u);
  EXPECT_EQ(sizeof(KrlData), 132u);
  EXPECT_EQ(sizeof(IntfStatistics), 20u);
  EXPECT_EQ(sizeof(IntfState), 40u);
  EXPECT_EQ(sizeof(RobotState), 36u);
  EXPECT_EQ(sizeof(RobotData), 700u);
  EXPECT_EQ(sizeof(RobotCommand), 236u);
  EXPECT_EQ(sizeof(MsrData), 916u);
  EXPECT_EQ(sizeof(CmdData), 376u);
  EXPECT_EQ(sizeof(MsrData), 8u + 132u + 40u + 36u + 700u);
  EXPECT_EQ(sizeof(CmdData), 8u + 132u + 236u);
}

TEST(FriProtocol, FloatSelfTestPattern) {
  // friComm.h's self-test: the bit pattern 0x40490FDB is pi, stored as DB 0F 49 40.
  const uint32_t pattern = 0x40490FDBu;
  float f = 0;
  std::memcpy(&f, &pattern, 4);
  EXPECT_GT(f, 3.141592f);
  EXPECT_LT(f, 3.141593f);
  uint8_t bytes[4];
  std::memcpy(bytes, &pattern, 4);
  EXPECT_EQ(bytes[0], 0xDB);
  EXPECT_EQ(bytes[1], 0x0F);
  EXPECT_EQ(bytes[2], 0x49);
  EXPECT_EQ(bytes[3], 0x40);
}

TEST(FriProtocol, MeasurementOffsetsMatchBytesWrittenFromTheFactSheet) {
  const std::vector<uint8_t> b = handBuiltMeasurement();
  MsrData m{};
  ASSERT_EQ(decodeMeasurement(b, m), DecodeError::kOk);
  EXPECT_EQ(m.head.send_seq_count, 4242);
  EXPECT_EQ(m.head.refl_seq_count, 17);
  EXPECT_EQ(m.head.packet_size, 916);
  EXPECT_EQ(m.head.datagram_id, 0x2006);
  EXPECT_EQ(m.krl.real_data[0], 100.0f);
  EXPECT_EQ(m.krl.real_data[15], 115.0f);
  EXPECT_EQ(m.krl.int_data[0], -3);
  EXPECT_EQ(m.krl.int_data[15], -18);
  EXPECT_EQ(m.krl.bool_data, 0x8001);
  EXPECT_TRUE(krlBool(m.krl, 1));
  EXPECT_TRUE(krlBool(m.krl, 16));
  EXPECT_FALSE(krlBool(m.krl, 2));
  EXPECT_EQ(m.intf.timestamp, 12.5f);
  EXPECT_EQ(toState(m.intf.state), State::kCmd);
  EXPECT_EQ(toQuality(m.intf.quality), Quality::kPerfect);
  EXPECT_EQ(m.intf.desired_msr_sample_time, 0.002f);
  EXPECT_EQ(m.intf.desired_cmd_sample_time, 0.004f);
  EXPECT_EQ(m.intf.safety_limits, 0.75f);
  EXPECT_EQ(m.intf.stat.answer_rate, 0.99f);
  EXPECT_EQ(m.intf.stat.latency, 0.0005f);
  EXPECT_EQ(m.intf.stat.jitter, 0.0001f);
  EXPECT_EQ(m.intf.stat.miss_rate, 0.01f);
  EXPECT_EQ(m.intf.stat.miss_counter, 123456u);
  EXPECT_EQ(m.robot.power, 0x7F);
  EXPECT_EQ(toControl(m.robot.control), Control::kJointImpedance);
  EXPECT_EQ(m.robot.error, 0x04);
  EXPECT_EQ(m.robot.warning, 0x40);
  // Every array's first and last element sits at the offset listed in the fact sheet.
  auto at = [](size_t off) { return 1000.0f + static_cast<float>(off); };
  EXPECT_EQ(m.robot.temperature[0], at(188));
  EXPECT_EQ(m.robot.temperature[6], at(188 + 24));
  EXPECT_EQ(m.data.msr_jnt_pos[0], at(216));
  EXPECT_EQ(m.data.msr_jnt_pos[6], at(216 + 24));
  EXPECT_EQ(m.data.msr_cart_pos[0], at(244));
  EXPECT_EQ(m.data.msr_cart_pos[11], at(244 + 44));
  EXPECT_EQ(m.data.cmd_jnt_pos[0], at(292));
  EXPECT_EQ(m.data.cmd_jnt_pos_fri_offset[0], at(320));
  EXPECT_EQ(m.data.cmd_cart_pos[0], at(348));
  EXPECT_EQ(m.data.cmd_cart_pos_fri_offset[0], at(396));
  EXPECT_EQ(m.data.msr_jnt_trq[0], at(444));
  EXPECT_EQ(m.data.est_ext_jnt_trq[0], at(472));
  EXPECT_EQ(m.data.est_ext_tcp_ft[0], at(500));
  EXPECT_EQ(m.data.est_ext_tcp_ft[5], at(500 + 20));
  EXPECT_EQ(m.data.jacobian[0], at(524));
  EXPECT_EQ(m.data.jacobian[41], at(524 + 164));
  EXPECT_EQ(m.data.mass_matrix[0], at(692));
  EXPECT_EQ(m.data.mass_matrix[48], at(692 + 192));
  EXPECT_EQ(m.data.gravity[0], at(888));
  EXPECT_EQ(m.data.gravity[6], at(888 + 24));
}

TEST(FriProtocol, CommandOffsetsMatchTheFactSheet) {
  CmdData c{};
  stampCommandHeader(c, 0xABCD, 0x1234);
  c.krl.int_data[15] = 10;
  c.krl.bool_data = 0x0002;
  c.cmd.cmd_flags = flags::kJntPos | flags::kJntTrq;
  c.cmd.jnt_pos[0] = 1.5f;
  c.cmd.cart_pos[0] = 2.5f;
  c.cmd.add_jnt_trq[0] = 3.5f;
  c.cmd.add_tcp_ft[0] = 4.5f;
  c.cmd.jnt_stiffness[0] = 5.5f;
  c.cmd.jnt_damping[0] = 6.5f;
  c.cmd.cart_stiffness[0] = 7.5f;
  c.cmd.cart_damping[5] = 8.5f;
  const std::vector<uint8_t> b = bytesOf(c);
  auto u16 = [&](size_t off) { return static_cast<uint16_t>(b[off] | (b[off + 1] << 8)); };
  auto f32 = [&](size_t off) {
    float f;
    std::memcpy(&f, &b[off], 4);
    return f;
  };
  auto u32 = [&](size_t off) {
    uint32_t v = 0;
    for (size_t i = 0; i < 4; ++i) v |= static_cast<uint32_t>(b[off + i]) << (8 * i);
    return v;
  };
  EXPECT_EQ(u16(0), 0xABCD);
  EXPECT_EQ(u16(2), 0x1234);
  EXPECT_EQ(u16(4), 376);
  EXPECT_EQ(u16(6), 0x1005);
  EXPECT_EQ(u32(72 + 60), 10u);  // $FRI_FRM_INT[16]
  EXPECT_EQ(u16(136), 0x0002);
  EXPECT_EQ(u32(140), 0x0005u);
  EXPECT_EQ(f32(144), 1.5f);
  EXPECT_EQ(f32(172), 2.5f);
  EXPECT_EQ(f32(220), 3.5f);
  EXPECT_EQ(f32(248), 4.5f);
  EXPECT_EQ(f32(272), 5.5f);
  EXPECT_EQ(f32(300), 6.5f);
  EXPECT_EQ(f32(328), 7.5f);
  EXPECT_EQ(f32(352 + 20), 8.5f);
}

TEST(FriProtocol, ConstantsMatchTheFactSheet) {
  EXPECT_EQ(kMsrDatagramId, 8198);
  EXPECT_EQ(kCmdDatagramId, 4101);
  EXPECT_EQ(kDefaultPort, 49938);
  EXPECT_EQ(flags::kJntPos, 0x0001u);
  EXPECT_EQ(flags::kJntTrq, 0x0004u);
  EXPECT_EQ(flags::kJntStiff, 0x0010u);
  EXPECT_EQ(flags::kJntDamp, 0x0020u);
  EXPECT_EQ(flags::kCartPos, 0x0100u);
  EXPECT_EQ(flags::kTcpFt, 0x0400u);
  EXPECT_EQ(flags::kCartStiff, 0x1000u);
  EXPECT_EQ(flags::kCartDamp, 0x2000u);
  // Quality order: UNACCEPTABLE < BAD < OK < PERFECT.
  EXPECT_LT(static_cast<int>(Quality::kUnacceptable), static_cast<int>(Quality::kBad));
  EXPECT_LT(static_cast<int>(Quality::kBad), static_cast<int>(Quality::kOk));
  EXPECT_LT(static_cast<int>(Quality::kOk), static_cast<int>(Quality::kPerfect));
  EXPECT_EQ(toQuality(0xFFFF), Quality::kInvalid);
  EXPECT_EQ(toState(0xFFFF), State::kInvalid);
}

TEST(FriProtocol, MeasurementRoundTrip) {
  MsrData in = validMeasurement();
  for (int i = 0; i < kJacobianSize; ++i) in.data.jacobian[i] = static_cast<float>(i) * 0.5f;
  in.krl.int_data[15] = 20;
  in.krl.real_data[3] = -1.25f;
  MsrData out{};
  ASSERT_EQ(decodeMeasurement(bytesOf(in), out), DecodeError::kOk);
  EXPECT_EQ(std::memcmp(&in, &out, sizeof(MsrData)), 0);
}

TEST(FriProtocol, CommandRoundTrip) {
  CmdData in{};
  stampCommandHeader(in, 65535, 3);
  in.cmd.cmd_flags = flags::kJntPos;
  for (int i = 0; i < kNumJoints; ++i) in.cmd.jnt_pos[i] = -0.3f * static_cast<float>(i);
  in.krl.int_data[14] = kKrlStrategyPosition;
  CmdData out{};
  ASSERT_EQ(decodeCommand(bytesOf(in), out), DecodeError::kOk);
  EXPECT_EQ(std::memcmp(&in, &out, sizeof(CmdData)), 0);
}

// Every rejection path of the measurement decoder, and that the output stays untouched.
TEST(FriProtocol, MeasurementRejections) {
  const MsrData good = validMeasurement();
  MsrData sentinel{};
  sentinel.head.send_seq_count = 777;
  auto expectReject = [&](const std::vector<uint8_t>& b, DecodeError expected) {
    MsrData out = sentinel;
    EXPECT_EQ(decodeMeasurement(b, out), expected) << toString(expected);
    EXPECT_EQ(out.head.send_seq_count, 777) << "output changed on " << toString(expected);
  };
  std::vector<uint8_t> b = bytesOf(good);
  expectReject(std::vector<uint8_t>(b.begin(), b.begin() + 915), DecodeError::kTooShort);
  expectReject({}, DecodeError::kTooShort);
  std::vector<uint8_t> longer = b;
  longer.push_back(0);
  expectReject(longer, DecodeError::kTooLong);

  MsrData m = good;
  m.head.datagram_id = kCmdDatagramId;
  expectReject(bytesOf(m), DecodeError::kWrongDatagramId);
  m = good;
  m.head.packet_size = 376;
  expectReject(bytesOf(m), DecodeError::kWrongPacketSize);
  m = good;
  m.intf.state = 3;
  expectReject(bytesOf(m), DecodeError::kBadState);
  m = good;
  m.intf.state = 0xFFFF;  // FRI_STATE_INVALID is not a state a KRC sends
  expectReject(bytesOf(m), DecodeError::kBadState);
  m = good;
  m.intf.quality = 4;
  expectReject(bytesOf(m), DecodeError::kBadQuality);
  m = good;
  m.robot.control = 10;  // a KRL strategy code is not a wire value
  expectReject(bytesOf(m), DecodeError::kBadControl);
  m = good;
  m.intf.desired_cmd_sample_time = 0.0005f;
  expectReject(bytesOf(m), DecodeError::kBadSampleTime);
  m = good;
  m.intf.desired_msr_sample_time = 0.2f;
  expectReject(bytesOf(m), DecodeError::kBadSampleTime);
  m = good;
  m.data.msr_jnt_pos[3] = kNaN;
  expectReject(bytesOf(m), DecodeError::kNonFinite);
  m = good;
  m.data.gravity[6] = kInf;
  expectReject(bytesOf(m), DecodeError::kNonFinite);
  m = good;
  m.intf.timestamp = kNaN;
  expectReject(bytesOf(m), DecodeError::kNonFinite);
  m = good;
  m.krl.real_data[15] = -kInf;
  expectReject(bytesOf(m), DecodeError::kNonFinite);
  m = good;
  m.intf.stat.jitter = kNaN;
  expectReject(bytesOf(m), DecodeError::kNonFinite);
  m = good;
  m.robot.temperature[0] = kNaN;
  expectReject(bytesOf(m), DecodeError::kNonFinite);
  m = good;
  m.intf.desired_cmd_sample_time = kNaN;
  expectReject(bytesOf(m), DecodeError::kNonFinite);
  // The extremes of the cycle range are accepted.
  m = good;
  m.intf.desired_cmd_sample_time = 0.1f;
  m.intf.desired_msr_sample_time = 0.001f;
  MsrData out{};
  EXPECT_EQ(decodeMeasurement(bytesOf(m), out), DecodeError::kOk);
}

TEST(FriProtocol, CommandRejections) {
  CmdData good{};
  stampCommandHeader(good, 1, 1);
  auto reject = [&](const std::vector<uint8_t>& b) {
    CmdData out{};
    out.head.send_seq_count = 99;
    const DecodeError e = decodeCommand(b, out);
    EXPECT_EQ(out.head.send_seq_count, 99);
    return e;
  };
  const std::vector<uint8_t> b = bytesOf(good);
  EXPECT_EQ(reject(std::vector<uint8_t>(b.begin(), b.end() - 1)), DecodeError::kTooShort);
  std::vector<uint8_t> longer = b;
  longer.push_back(1);
  EXPECT_EQ(reject(longer), DecodeError::kTooLong);
  CmdData c = good;
  c.head.datagram_id = kMsrDatagramId;
  EXPECT_EQ(reject(bytesOf(c)), DecodeError::kWrongDatagramId);
  c = good;
  c.head.packet_size = 916;
  EXPECT_EQ(reject(bytesOf(c)), DecodeError::kWrongPacketSize);
  c = good;
  c.cmd.jnt_pos[0] = kNaN;
  EXPECT_EQ(reject(bytesOf(c)), DecodeError::kNonFinite);
  c = good;
  c.cmd.cart_damping[5] = kInf;
  EXPECT_EQ(reject(bytesOf(c)), DecodeError::kNonFinite);
  c = good;
  c.krl.real_data[0] = kNaN;
  EXPECT_EQ(reject(bytesOf(c)), DecodeError::kNonFinite);
  // A measurement datagram is not a command.
  EXPECT_EQ(reject(bytesOf(validMeasurement())), DecodeError::kTooLong);
}

TEST(FriProtocol, EveryErrorHasAName) {
  for (int e = 0; e < kNumDecodeErrors; ++e) {
    EXPECT_STRNE(toString(static_cast<DecodeError>(e)), "unknown") << e;
  }
}

TEST(FriProtocol, SequenceDistanceWraps) {
  EXPECT_EQ(sequenceDistance(10, 11), 1);
  EXPECT_EQ(sequenceDistance(65535, 0), 1);
  EXPECT_EQ(sequenceDistance(0, 65535), -1);
  EXPECT_EQ(sequenceDistance(5, 5), 0);
  EXPECT_EQ(sequenceDistance(65530, 4), 10);
  EXPECT_EQ(sequenceDistance(100, 0), -100);
}

TEST(FriProtocol, KrlBoolSlots) {
  KrlData krl{};
  setKrlBool(krl, 1, true);
  setKrlBool(krl, 8, true);
  EXPECT_EQ(krl.bool_data, 0x0081);
  setKrlBool(krl, 1, false);
  EXPECT_EQ(krl.bool_data, 0x0080);
  setKrlBool(krl, 17, true);  // out of range: ignored
  setKrlBool(krl, 0, true);
  EXPECT_EQ(krl.bool_data, 0x0080);
  EXPECT_FALSE(krlBool(krl, 0));
  EXPECT_FALSE(krlBool(krl, 17));
}

TEST(FriProtocol, DecodeDoesNotAllocate) {
  const std::vector<uint8_t> b = bytesOf(validMeasurement());
  MsrData out{};
  test::AllocationCounter counter;
  for (int i = 0; i < 100; ++i) ASSERT_EQ(decodeMeasurement(b, out), DecodeError::kOk);
  EXPECT_EQ(counter.allocations(), 0);
}

// ---- order conversions ----------------------------------------------------------------------

TEST(FriConversions, JacobianRowsXYZRZRYRXBecomeVOmega) {
  float wire[kJacobianSize];
  // Row r of the wire holds 10*r + column.
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 7; ++c) wire[r * 7 + c] = static_cast<float>(10 * r + c);
  }
  const core::Jacobian6 J = jacobianFromKuka(wire);
  ASSERT_EQ(J.cols(), 7);
  for (int c = 0; c < 7; ++c) {
    EXPECT_EQ(J(0, c), 0 + c);   // X
    EXPECT_EQ(J(1, c), 10 + c);  // Y
    EXPECT_EQ(J(2, c), 20 + c);  // Z
    EXPECT_EQ(J(3, c), 50 + c);  // wx = wire row RX (5)
    EXPECT_EQ(J(4, c), 40 + c);  // wy = wire row RY (4)
    EXPECT_EQ(J(5, c), 30 + c);  // wz = wire row RZ (3)
  }
  float back[kJacobianSize];
  jacobianToKuka(J, back);
  EXPECT_EQ(std::memcmp(wire, back, sizeof(wire)), 0);
}

TEST(FriConversions, JacobianOfARotationAboutZShowsInRowRZ) {
  // A single joint turning about the task frame's z axis has angular velocity (0, 0, 1): on the
  // wire that is row 3 (RZ), conventionally row 5 (wz).
  float wire[kJacobianSize] = {};
  wire[3 * 7 + 0] = 1.0f;
  const core::Jacobian6 J = jacobianFromKuka(wire);
  EXPECT_EQ(J(5, 0), 1.0);
  EXPECT_EQ(J(3, 0), 0.0);
}

TEST(FriConversions, WrenchFxFyFzTzTyTxBecomesFxFyFzTxTyTz) {
  const float wire[6] = {1, 2, 3, 6, 5, 4};  // Fx Fy Fz Tz Ty Tx with Tx=4, Ty=5, Tz=6
  const core::Vector6 w = wrenchFromKuka(wire);
  EXPECT_EQ(w(0), 1);
  EXPECT_EQ(w(1), 2);
  EXPECT_EQ(w(2), 3);
  EXPECT_EQ(w(3), 4);  // Tx
  EXPECT_EQ(w(4), 5);  // Ty
  EXPECT_EQ(w(5), 6);  // Tz
  float back[6];
  wrenchToKuka(w, back);
  EXPECT_EQ(std::memcmp(wire, back, sizeof(wire)), 0);
}

TEST(FriConversions, FrameIsRowMajorThreeByFour) {
  const core::Isometry3 X =
      core::Isometry3(Eigen::Translation3d(0.1, -0.2, 0.3) *
                      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()));
  float wire[12];
  frameToKuka(X, wire);
  EXPECT_FLOAT_EQ(wire[3], 0.1f);
  EXPECT_FLOAT_EQ(wire[7], -0.2f);
  EXPECT_FLOAT_EQ(wire[11], 0.3f);
  EXPECT_FLOAT_EQ(wire[1], static_cast<float>(X.linear()(0, 1)));
  EXPECT_FLOAT_EQ(wire[4], static_cast<float>(X.linear()(1, 0)));
  const core::Isometry3 Y = frameFromKuka(wire);
  EXPECT_TRUE(Y.isApprox(X, 1e-6));
}

TEST(FriConversions, MassMatrixAndJoints) {
  float mass[49];
  for (int i = 0; i < 49; ++i) mass[i] = static_cast<float>(i);
  const core::JointMatrix M = massMatrixFromKuka(mass);
  EXPECT_EQ(M(1, 2), 9.0);
  EXPECT_EQ(M(2, 1), 15.0);
  float q[7] = {0, 1, 2, 3, 4, 5, 6};
  const core::JointVector v = jointsFromKuka(q);
  EXPECT_EQ(v.size(), 7);
  EXPECT_EQ(v(6), 6.0);
  float back[7];
  jointsToKuka(v, back);
  EXPECT_EQ(std::memcmp(q, back, sizeof(q)), 0);
}

}  // namespace
}  // namespace kitt::fri
