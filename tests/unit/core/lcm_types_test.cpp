// Fingerprints of the message types. lwr_status_t and lwr_command_t must hash like Drake's
// lcmt_iiwa_status / lcmt_iiwa_command: the expected values are computed here from Drake's field
// lists with LCM's fingerprint algorithm (member names, primitive type names and dimensions; not
// the package or struct name), and pinned.

#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "kitt/demonstration_t.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/test/paths.hpp"

namespace {

struct Member {
  std::string name;
  std::string type;  // primitive type name
  std::string dim;   // "" for a scalar; the sizing member for a variable array
};

// LCM's hash step: v = ((v << 8) ^ (v >> 55)) + c on a signed 64-bit value (arithmetic shift),
// with c a (signed) char.
int64_t hashUpdate(int64_t v, char c) {
  const auto shifted = static_cast<int64_t>(static_cast<uint64_t>(v) << 8);
  return static_cast<int64_t>(static_cast<uint64_t>(shifted ^ (v >> 55)) +
                              static_cast<uint64_t>(static_cast<int64_t>(c)));
}

int64_t hashString(int64_t v, const std::string& s) {
  v = hashUpdate(v, static_cast<char>(s.size()));
  for (char c : s) v = hashUpdate(v, c);
  return v;
}

// Fingerprint of a struct of primitive members, as lcm-gen emits it (base hash rotated left 1).
uint64_t fingerprint(const std::vector<Member>& members) {
  int64_t v = 0x12345678;
  for (const Member& m : members) {
    v = hashString(v, m.name);
    v = hashString(v, m.type);
    if (m.dim.empty()) {
      v = hashUpdate(v, 0);
    } else {
      v = hashUpdate(v, 1);  // one dimension
      v = hashUpdate(v, 1);  // variable size (LCM_VAR)
      v = hashString(v, m.dim);
    }
  }
  const auto u = static_cast<uint64_t>(v);
  return (u << 1) + ((u >> 63) & 1U);
}

const std::vector<Member> kDrakeIiwaStatus = {
    {"utime", "int64_t", ""},
    {"num_joints", "int32_t", ""},
    {"joint_position_measured", "double", "num_joints"},
    {"joint_velocity_estimated", "double", "num_joints"},
    {"joint_position_commanded", "double", "num_joints"},
    {"joint_position_ipo", "double", "num_joints"},
    {"joint_torque_measured", "double", "num_joints"},
    {"joint_torque_commanded", "double", "num_joints"},
    {"joint_torque_external", "double", "num_joints"},
};

const std::vector<Member> kDrakeIiwaCommand = {
    {"utime", "int64_t", ""},
    {"num_joints", "int32_t", ""},
    {"joint_position", "double", "num_joints"},
    {"num_torques", "int32_t", ""},
    {"joint_torque", "double", "num_torques"},
};

TEST(LcmTypes, StatusHasDrakesIiwaStatusFingerprint) {
  const uint64_t drake = fingerprint(kDrakeIiwaStatus);
  // Value published for drake.lcmt_iiwa_status.
  EXPECT_EQ(drake, 0xf16fb804284abca3ULL);
  EXPECT_EQ(static_cast<uint64_t>(kitt::lwr_status_t::getHash()), drake);
}

TEST(LcmTypes, CommandHasDrakesIiwaCommandFingerprint) {
  EXPECT_EQ(static_cast<uint64_t>(kitt::lwr_command_t::getHash()),
            fingerprint(kDrakeIiwaCommand));
}

TEST(LcmTypes, TheHashSeesFieldNames) {
  std::vector<Member> renamed = kDrakeIiwaCommand;
  renamed[2].name = "joint_positions";
  EXPECT_NE(fingerprint(renamed), fingerprint(kDrakeIiwaCommand));
}

TEST(LcmTypes, OtherTypesHaveDistinctFingerprints) {
  const std::vector<uint64_t> hashes = {
      static_cast<uint64_t>(kitt::lwr_status_t::getHash()),
      static_cast<uint64_t>(kitt::lwr_command_t::getHash()),
      static_cast<uint64_t>(kitt::lwr_fri_state_t::getHash()),
      static_cast<uint64_t>(kitt::teach_command_t::getHash()),
      static_cast<uint64_t>(kitt::demonstration_t::getHash()),
      static_cast<uint64_t>(kitt::primitive_t::getHash()),
  };
  for (size_t i = 0; i < hashes.size(); ++i) {
    for (size_t j = i + 1; j < hashes.size(); ++j) EXPECT_NE(hashes[i], hashes[j]);
  }
}

TEST(LcmTypes, DecodeRejectsAForeignFingerprint) {
  kitt::lwr_command_t cmd;
  cmd.utime = 1;
  cmd.num_joints = 0;
  cmd.num_torques = 0;
  std::vector<uint8_t> buf(static_cast<size_t>(cmd.getEncodedSize()));
  cmd.encode(buf.data(), 0, static_cast<int>(buf.size()));
  kitt::lwr_status_t status;
  EXPECT_LT(status.decode(buf.data(), 0, static_cast<int>(buf.size())), 0);
}

// The decoders carry kitt's bounds checks (cmake/KittLcmGuard.cmake, fuzz/README.md finding
// LCM-1): lcm-gen 1.3.1's resized a vector to a count read from the message before checking the
// bytes (a 2^31 - 1 count of strings asked for 64 GiB: std::bad_alloc), threw std::length_error
// on a negative count and on a string length < 1. Each now fails like any short message.

template <class M>
std::vector<uint8_t> encodedBytes(const M& m) {
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return buf;
}

void putInt32(std::vector<uint8_t>& buf, size_t at, int32_t v) {
  const auto u = static_cast<uint32_t>(v);
  for (size_t i = 0; i < 4; ++i) buf[at + i] = static_cast<uint8_t>(u >> (24 - 8 * i));
}

template <class M>
int decodeNoThrow(const std::vector<uint8_t>& buf) {
  M m;
  int got = 0;
  EXPECT_NO_THROW(got = m.decode(buf.data(), 0, static_cast<int>(buf.size())));
  return got;
}

TEST(LcmDecode, ArrayCountsTheMessageCannotHoldAreRejected) {
  kitt::demonstration_t d;
  d.id = "a";
  d.primitive = "ee";
  d.source = "s";
  d.num_samples = 0;
  d.num_dims = 0;
  const std::vector<uint8_t> valid = encodedBytes(d);
  EXPECT_EQ(decodeNoThrow<kitt::demonstration_t>(valid), static_cast<int>(valid.size()));
  // With no samples and no dimensions, num_samples and num_dims are the last 8 bytes.
  const size_t num_dims_at = valid.size() - 4;
  for (const int32_t count : {std::numeric_limits<int32_t>::max(), 1000, -1,
                              std::numeric_limits<int32_t>::min()}) {
    SCOPED_TRACE("num_dims = " + std::to_string(count));
    std::vector<uint8_t> bad = valid;
    putInt32(bad, num_dims_at, count);
    EXPECT_LT(decodeNoThrow<kitt::demonstration_t>(bad), 0);
  }
  // num_samples sizes arrays of doubles: a huge count allocated (2^31 - 1: 16 GiB) before the
  // check, a negative one threw.
  for (const int32_t count : {1000, -1, std::numeric_limits<int32_t>::min()}) {
    SCOPED_TRACE("num_samples = " + std::to_string(count));
    std::vector<uint8_t> bad = valid;
    putInt32(bad, num_dims_at - 4, count);
    EXPECT_LT(decodeNoThrow<kitt::demonstration_t>(bad), 0);
  }
}

TEST(LcmDecode, StringLengthsBelowOneAreRejected) {
  kitt::teach_command_t c;
  c.primitive = "";
  c.num_params = 0;
  const std::vector<uint8_t> valid = encodedBytes(c);
  EXPECT_EQ(decodeNoThrow<kitt::teach_command_t>(valid), static_cast<int>(valid.size()));
  // fingerprint, utime, sequence, command: the primitive's length (1: the NUL) at byte 21.
  ASSERT_EQ(valid[24], 1);
  for (const int32_t length : {0, -1, std::numeric_limits<int32_t>::min()}) {
    SCOPED_TRACE("length = " + std::to_string(length));
    std::vector<uint8_t> bad = valid;
    putInt32(bad, 21, length);
    EXPECT_LT(decodeNoThrow<kitt::teach_command_t>(bad), 0);
  }
}

TEST(LcmDecode, TheFuzzerFindingDecodesToAnError) {
  // fuzz/seeds/lcm_messages: the first byte picks the type (2: lwr_fri_state_t), the rest is the
  // message after its fingerprint.
  std::ifstream in(kitt::test::sourcePath("fuzz/seeds/lcm_messages/lcm_string_length_below_1.bin"),
                   std::ios::binary);
  ASSERT_TRUE(in.good());
  const std::vector<uint8_t> input((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  ASSERT_GT(input.size(), 1u);
  ASSERT_EQ(input[0] % 12, 2);
  std::vector<uint8_t> wire(8);
  const auto hash = static_cast<uint64_t>(kitt::lwr_fri_state_t::getHash());
  for (size_t i = 0; i < 8; ++i) wire[i] = static_cast<uint8_t>(hash >> (56 - 8 * i));
  wire.insert(wire.end(), input.begin() + 1, input.end());
  EXPECT_LT(decodeNoThrow<kitt::lwr_fri_state_t>(wire), 0);
}

}  // namespace
