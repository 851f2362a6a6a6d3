// Fingerprints of the message types. lwr_status_t and lwr_command_t must hash like Drake's
// lcmt_iiwa_status / lcmt_iiwa_command: the expected values are computed here from Drake's field
// lists with LCM's fingerprint algorithm (member names, primitive type names and dimensions; not
// the package or struct name), and pinned.

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "kitt/demonstration_t.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/teach_command_t.hpp"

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

}  // namespace
