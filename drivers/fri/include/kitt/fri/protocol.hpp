#pragma once
/// @file
/// Wire format of KUKA's Fast Research Interface 1.x (LWR 4 / 4+ on a KRC2lr), written from the
/// published facts, not from KUKA's header: the 916-byte measurement datagram (KRC -> remote) and
/// the 376-byte command datagram (remote -> KRC). Sources: friComm.h rev 1.17 (sizes, offsets,
/// constants, field meanings), Stanford FRI Library v1.2 FRICommunication.h (the same layout),
/// Schreiber et al., "The Fast Research Interface for the KUKA Lightweight Robot", ICRA 2010
/// workshop (timing, modes).
///
/// Encoding: little-endian, IEEE-754 float32 (no doubles), natural 4-byte alignment with no
/// implicit padding. The structs below have exactly the wire layout; static_asserts check every
/// size and offset, so (de)serialising is a byte copy on a little-endian host, followed by
/// validation.
///
/// Units on the wire: rad, m, Nm, N, s. Cartesian frames are the top three rows of a 4x4
/// homogeneous matrix, row-major. KUKA's orders differ from the usual ones: the Jacobian's
/// Cartesian rows are X Y Z RZ RY RX and force/torque vectors are Fx Fy Fz Tz Ty Tx
/// (conversions.hpp converts).
///
/// RT-safe: yes (no allocation, no exceptions, no locks).

#include <bit>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

namespace kitt::fri {

// ---- sizes and constants (friComm.h) -------------------------------------------------------

inline constexpr int kNumJoints = 7;       ///< LBR_MNJ, managed joints
inline constexpr int kUserSize = 16;       ///< FRI_USER_SIZE, KRL exchange slots per type
inline constexpr int kFrameSize = 12;      ///< FRI_CART_FRM_DIM, 3x4 row-major frame
inline constexpr int kCartVecSize = 6;     ///< FRI_CART_VEC
inline constexpr int kJacobianSize = 42;   ///< 6 x 7, row-major
inline constexpr int kMassMatrixSize = 49; ///< 7 x 7

inline constexpr uint16_t kMsrDatagramId = 0x2006;  ///< FRI_DATAGRAM_ID_MSR, KRC -> remote
inline constexpr uint16_t kCmdDatagramId = 0x1005;  ///< FRI_DATAGRAM_ID_CMD, remote -> KRC
inline constexpr std::size_t kMsrSize = 916;        ///< bytes of a measurement datagram
inline constexpr std::size_t kCmdSize = 376;        ///< bytes of a command datagram
inline constexpr uint16_t kDefaultPort = 49938;     ///< FRI_DEFAULT_SERVER_PORT (remote side)

/// Allowed range of the FRI cycle (friOpen argument), s (ICRA 2010 §III: 1..100 ms).
inline constexpr double kMinCycle = 0.001;
inline constexpr double kMaxCycle = 0.100;

/// FRI_STATE, in intf.state. kInvalid is -1 (0xFFFF on the wire).
enum class State : int { kInvalid = -1, kOff = 0, kMon = 1, kCmd = 2 };

/// FRI_QUALITY, in intf.quality, lowest to highest. BAD ranks above UNACCEPTABLE; BAD, OK and
/// PERFECT allow commanding. There is no "GOOD" in FRI 1.x.
enum class Quality : int { kInvalid = -1, kUnacceptable = 0, kBad = 1, kOk = 2, kPerfect = 3 };

/// FRI_CTRL, the active control strategy in robot.control (1/2/3 on the wire; KRL's
/// $stiffness.strategy uses 10/20/30 for the same strategies).
enum class Control : int { kOther = 0, kPosition = 1, kCartImpedance = 2, kJointImpedance = 3 };

/// KRL strategy codes ($stiffness.strategy); they appear only in the KRL handshake integers.
inline constexpr int32_t kKrlStrategyPosition = 10;
inline constexpr int32_t kKrlStrategyCartImpedance = 20;
inline constexpr int32_t kKrlStrategyJointImpedance = 30;

/// cmd.cmdFlags bits (FRI_CMD_*). JNTVEL and CARTVEL are not supported by the KRC.
namespace flags {
inline constexpr uint32_t kJntPos = 0x0001;
inline constexpr uint32_t kJntTrq = 0x0004;
inline constexpr uint32_t kJntStiff = 0x0010;
inline constexpr uint32_t kJntDamp = 0x0020;
inline constexpr uint32_t kCartPos = 0x0100;
inline constexpr uint32_t kTcpFt = 0x0400;
inline constexpr uint32_t kCartStiff = 0x1000;
inline constexpr uint32_t kCartDamp = 0x2000;
/// The flags of joint impedance control (FRI control 3): position, torque, stiffness, damping.
inline constexpr uint32_t kJointImpedance = kJntPos | kJntTrq | kJntStiff | kJntDamp;
}  // namespace flags

// ---- wire structs ----------------------------------------------------------------------------

/// Header of both datagrams (8 B).
struct Header {
  uint16_t send_seq_count;  ///< the sender's own counter, +1 per packet, wraps after 65535
  uint16_t refl_seq_count;  ///< the last send_seq_count received from the peer, mirrored
  uint16_t packet_size;     ///< total datagram size: 916 (MSR) or 376 (CMD)
  uint16_t datagram_id;     ///< kMsrDatagramId or kCmdDatagramId
};

/// KRL exchange block (132 B). In MSR: $FRI_TO_REA/INT/BOOL; in CMD: $FRI_FRM_REA/INT/BOOL
/// (TO = KRC -> remote, FRM = remote -> KRC). KRL index k (1..16) is C index k-1; bool bit i is
/// KRL index i+1.
struct KrlData {
  float real_data[kUserSize];
  int32_t int_data[kUserSize];
  uint16_t bool_data;
  uint16_t fill;
};

/// KRC statistics over the last 100 packets (20 B).
struct IntfStatistics {
  float answer_rate;      ///< 0..1, fraction of answered packets
  float latency;          ///< s, average (includes KUKA internal delays)
  float jitter;           ///< s, average
  float miss_rate;        ///< 0..1, fraction of missing answers
  uint32_t miss_counter;  ///< total missing answers
};

/// Interface state (40 B).
struct IntfState {
  float timestamp;                ///< KRC system time, s (float32: see driver.hpp on resolution)
  uint16_t state;                 ///< a State value
  uint16_t quality;               ///< a Quality value
  float desired_msr_sample_time;  ///< s, period of MSR packets
  float desired_cmd_sample_time;  ///< s, period of CMD packets (the FRI cycle)
  float safety_limits;            ///< scaling of the FRI safety limits, 0..1 (friStart argument)
  IntfStatistics stat;
};

/// Drive state (36 B). power/error/warning are bitfields, bit i = joint A(i+1).
struct RobotState {
  uint16_t power;    ///< drives powered (non-zero: some drive on; 0x7F: all seven on)
  uint16_t control;  ///< a Control value
  uint16_t error;    ///< drive errors (lead to power off)
  uint16_t warning;  ///< drive warnings
  float temperature[kNumJoints];  ///< drive temperatures (unit unconfirmed, presumably °C)
};

/// Measured robot data (700 B = 175 floats), in this exact wire order (note msr_cart_pos comes
/// before cmd_jnt_pos).
struct RobotData {
  float msr_jnt_pos[kNumJoints];              ///< measured joint angles, rad
  float msr_cart_pos[kFrameSize];             ///< measured frame ($stiffness.base/tool), m
  float cmd_jnt_pos[kNumJoints];              ///< commanded joint angles before FRI, rad
  float cmd_jnt_pos_fri_offset[kNumJoints];   ///< joint offset commanded by FRI, rad
  float cmd_cart_pos[kFrameSize];             ///< commanded frame before FRI, m
  float cmd_cart_pos_fri_offset[kFrameSize];  ///< frame offset due to FRI
  float msr_jnt_trq[kNumJoints];              ///< measured joint torques, Nm
  float est_ext_jnt_trq[kNumJoints];          ///< estimated external joint torques, Nm
  float est_ext_tcp_ft[kCartVecSize];         ///< external TCP F/T, N/Nm, Fx Fy Fz Tz Ty Tx
  float jacobian[kJacobianSize];              ///< 6x7 row-major, rows X Y Z RZ RY RX
  float mass_matrix[kMassMatrixSize];         ///< 7x7 row-major
  float gravity[kNumJoints];                  ///< gravity joint torques, Nm
};

/// Command block (236 B).
struct RobotCommand {
  uint32_t cmd_flags;                    ///< which fields are valid (flags::*); MON only
  float jnt_pos[kNumJoints];             ///< rad (flags::kJntPos)
  float cart_pos[kFrameSize];            ///< 3x4 frame, m (flags::kCartPos)
  float add_jnt_trq[kNumJoints];         ///< additional joint torque, Nm (flags::kJntTrq)
  float add_tcp_ft[kCartVecSize];        ///< N/Nm, Fx Fy Fz Tz Ty Tx (flags::kTcpFt)
  float jnt_stiffness[kNumJoints];       ///< Nm/rad (flags::kJntStiff)
  float jnt_damping[kNumJoints];         ///< normalised (flags::kJntDamp)
  float cart_stiffness[kCartVecSize];    ///< N/m, Nm/rad, x y z Rz Ry Rx (flags::kCartStiff)
  float cart_damping[kCartVecSize];      ///< normalised, x y z Rz Ry Rx (flags::kCartDamp)
};

/// Measurement datagram, KRC -> remote (916 B).
struct MsrData {
  Header head;
  KrlData krl;
  IntfState intf;
  RobotState robot;
  RobotData data;
};

/// Command datagram, remote -> KRC (376 B).
struct CmdData {
  Header head;
  KrlData krl;
  RobotCommand cmd;
};

// ---- layout checks: every size and offset of the fact sheet ----------------------------------

static_assert(std::endian::native == std::endian::little,
              "the FRI wire format is little-endian; this codec copies bytes");
static_assert(std::numeric_limits<float>::is_iec559 && sizeof(float) == 4);

static_assert(sizeof(Header) == 8);
static_assert(sizeof(KrlData) == 132);
static_assert(sizeof(IntfStatistics) == 20);
static_assert(sizeof(IntfState) == 40);
static_assert(sizeof(RobotState) == 36);
static_assert(sizeof(RobotData) == 700);
static_assert(sizeof(RobotCommand) == 236);
static_assert(sizeof(MsrData) == kMsrSize);
static_assert(sizeof(CmdData) == kCmdSize);

static_assert(offsetof(MsrData, head.send_seq_count) == 0);
static_assert(offsetof(MsrData, head.refl_seq_count) == 2);
static_assert(offsetof(MsrData, head.packet_size) == 4);
static_assert(offsetof(MsrData, head.datagram_id) == 6);
static_assert(offsetof(MsrData, krl.real_data) == 8);
static_assert(offsetof(MsrData, krl.int_data) == 72);
static_assert(offsetof(MsrData, krl.bool_data) == 136);
static_assert(offsetof(MsrData, krl.fill) == 138);
static_assert(offsetof(MsrData, intf.timestamp) == 140);
static_assert(offsetof(MsrData, intf.state) == 144);
static_assert(offsetof(MsrData, intf.quality) == 146);
static_assert(offsetof(MsrData, intf.desired_msr_sample_time) == 148);
static_assert(offsetof(MsrData, intf.desired_cmd_sample_time) == 152);
static_assert(offsetof(MsrData, intf.safety_limits) == 156);
static_assert(offsetof(MsrData, intf.stat.answer_rate) == 160);
static_assert(offsetof(MsrData, intf.stat.latency) == 164);
static_assert(offsetof(MsrData, intf.stat.jitter) == 168);
static_assert(offsetof(MsrData, intf.stat.miss_rate) == 172);
static_assert(offsetof(MsrData, intf.stat.miss_counter) == 176);
static_assert(offsetof(MsrData, robot.power) == 180);
static_assert(offsetof(MsrData, robot.control) == 182);
static_assert(offsetof(MsrData, robot.error) == 184);
static_assert(offsetof(MsrData, robot.warning) == 186);
static_assert(offsetof(MsrData, robot.temperature) == 188);
static_assert(offsetof(MsrData, data.msr_jnt_pos) == 216);
static_assert(offsetof(MsrData, data.msr_cart_pos) == 244);
static_assert(offsetof(MsrData, data.cmd_jnt_pos) == 292);
static_assert(offsetof(MsrData, data.cmd_jnt_pos_fri_offset) == 320);
static_assert(offsetof(MsrData, data.cmd_cart_pos) == 348);
static_assert(offsetof(MsrData, data.cmd_cart_pos_fri_offset) == 396);
static_assert(offsetof(MsrData, data.msr_jnt_trq) == 444);
static_assert(offsetof(MsrData, data.est_ext_jnt_trq) == 472);
static_assert(offsetof(MsrData, data.est_ext_tcp_ft) == 500);
static_assert(offsetof(MsrData, data.jacobian) == 524);
static_assert(offsetof(MsrData, data.mass_matrix) == 692);
static_assert(offsetof(MsrData, data.gravity) == 888);

static_assert(offsetof(CmdData, head) == 0);
static_assert(offsetof(CmdData, krl) == 8);
static_assert(offsetof(CmdData, krl.bool_data) == 136);
static_assert(offsetof(CmdData, cmd.cmd_flags) == 140);
static_assert(offsetof(CmdData, cmd.jnt_pos) == 144);
static_assert(offsetof(CmdData, cmd.cart_pos) == 172);
static_assert(offsetof(CmdData, cmd.add_jnt_trq) == 220);
static_assert(offsetof(CmdData, cmd.add_tcp_ft) == 248);
static_assert(offsetof(CmdData, cmd.jnt_stiffness) == 272);
static_assert(offsetof(CmdData, cmd.jnt_damping) == 300);
static_assert(offsetof(CmdData, cmd.cart_stiffness) == 328);
static_assert(offsetof(CmdData, cmd.cart_damping) == 352);

// ---- codec -----------------------------------------------------------------------------------

/// Why a datagram was rejected. Decoders leave the output untouched on anything but kOk.
enum class DecodeError : uint8_t {
  kOk = 0,
  kTooShort,          ///< fewer bytes than the datagram size (a truncated datagram)
  kTooLong,           ///< more bytes than the datagram size
  kWrongDatagramId,   ///< head.datagram_id is not the expected id (e.g. a CMD sent to the remote)
  kWrongPacketSize,   ///< head.packet_size disagrees with the datagram size
  kBadState,          ///< intf.state is not OFF, MON or CMD
  kBadQuality,        ///< intf.quality is not UNACCEPTABLE..PERFECT
  kBadControl,        ///< robot.control is not 0..3
  kBadSampleTime,     ///< a desired sample time outside 1..100 ms
  kNonFinite,         ///< a NaN or Inf in any float field
};
inline constexpr int kNumDecodeErrors = 10;

/// Short stable name ("ok", "too_short", ...), for counters and logs.
const char* toString(DecodeError error);

/// Validate and decode a measurement datagram (KRC -> remote). Accepts exactly kMsrSize bytes
/// with datagram id kMsrDatagramId, packet size 916, a known state, quality and control, sample
/// times within [kMinCycle, kMaxCycle] (with a float tolerance) and only finite floats.
DecodeError decodeMeasurement(std::span<const uint8_t> bytes, MsrData& out);

/// Validate and decode a command datagram (remote -> KRC): exactly kCmdSize bytes, id
/// kCmdDatagramId, packet size 376, finite floats.
DecodeError decodeCommand(std::span<const uint8_t> bytes, CmdData& out);

/// Copy @p msr to @p out (kMsrSize bytes). Does not touch the header: the sender stamps it.
void encodeMeasurement(const MsrData& msr, std::span<uint8_t, kMsrSize> out);
/// Copy @p cmd to @p out (kCmdSize bytes).
void encodeCommand(const CmdData& cmd, std::span<uint8_t, kCmdSize> out);

/// Fill the header fields of a datagram being sent: own counter, mirrored counter, size, id.
void stampMeasurementHeader(MsrData& msr, uint16_t send_seq, uint16_t refl_seq);
void stampCommandHeader(CmdData& cmd, uint16_t send_seq, uint16_t refl_seq);

/// Wire state/quality/control as enums (kInvalid for values outside the known set).
State toState(uint16_t wire);
Quality toQuality(uint16_t wire);
Control toControl(uint16_t wire);
const char* toString(State state);
const char* toString(Quality quality);

/// Signed distance from @p from to @p to on the wrapping uint16 sequence counter, in
/// [-32768, 32767]: +1 for the next packet, 0 for a duplicate, negative for an older one.
int sequenceDistance(uint16_t from, uint16_t to);

/// Bool slot helpers: KRL index 1..16 <-> bit (index - 1).
bool krlBool(const KrlData& krl, int krl_index);
void setKrlBool(KrlData& krl, int krl_index, bool value);

}  // namespace kitt::fri
