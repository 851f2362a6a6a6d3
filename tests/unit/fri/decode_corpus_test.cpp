// The datagram decoders and the driver step over a seeded corpus of 200k random and mutated
// datagrams (the bounded fuzz run of the g++ build; the libFuzzer target is fri_decode_fuzz).
// Invariants: no crash; an accepted datagram re-encodes to the same bytes; every answer the
// driver produces is finite and within the joint limits.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "kitt/fri/driver.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::fri {
namespace {

MsrData validMeasurement(uint16_t seq, float t) {
  MsrData m{};
  stampMeasurementHeader(m, seq, 0);
  m.intf.timestamp = t;
  m.intf.state = static_cast<uint16_t>(State::kCmd);
  m.intf.quality = static_cast<uint16_t>(Quality::kPerfect);
  m.intf.desired_msr_sample_time = 0.001f;
  m.intf.desired_cmd_sample_time = 0.001f;
  m.intf.safety_limits = 1.0f;
  m.robot.power = kAllDrives;
  m.robot.control = static_cast<uint16_t>(Control::kPosition);
  const float home[7] = {0, 0.85f, 0, -1.6f, 0, 0.7f, 0};
  for (int j = 0; j < kNumJoints; ++j) {
    m.data.msr_jnt_pos[j] = home[j];
    m.data.cmd_jnt_pos[j] = home[j];
  }
  return m;
}

TEST(FriDecodeCorpus, RandomAndMutatedDatagrams) {
  const auto model = core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  DriverParams params = DriverParams::fromModel(model);
  params.start_guard = 0.0;
  DriverState state;
  DriverOutput out;
  std::mt19937 rng(20240601);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int accepted = 0;
  int stepped = 0;
  int64_t host_us = 1'000'000;
  uint16_t seq = 0;
  float t = 10.0f;
  std::vector<uint8_t> bytes;
  for (int i = 0; i < 200000; ++i) {
    const double kind = unit(rng);
    ++seq;
    t += 0.001f;
    host_us += 1000;
    MsrData base = validMeasurement(seq, t);
    bytes.resize(kMsrSize);
    std::memcpy(bytes.data(), &base, kMsrSize);
    if (kind < 0.1) {
      // Random bytes of a random length.
      bytes.resize(static_cast<size_t>(unit(rng) * 1200.0));
      for (uint8_t& b : bytes) b = static_cast<uint8_t>(byte(rng));
    } else if (kind < 0.2) {
      bytes.resize(static_cast<size_t>(unit(rng) * kMsrSize));  // truncated
    } else if (kind < 0.8) {
      const int flips = 1 + static_cast<int>(unit(rng) * 8.0);
      for (int f = 0; f < flips; ++f) {
        const auto at = static_cast<size_t>(unit(rng) * kMsrSize) % kMsrSize;
        bytes[at] = static_cast<uint8_t>(bytes[at] ^ (1u << (byte(rng) % 8)));
      }
    } else if (kind < 0.9) {
      // Overwrite one float field with a special value.
      const float specials[] = {NAN, INFINITY, -INFINITY, 1e30f, -1e30f, 0.0f, 1e-40f};
      const float v = specials[static_cast<size_t>(byte(rng)) % 7];
      const auto at = 4 * (static_cast<size_t>(unit(rng) * (kMsrSize / 4)) % (kMsrSize / 4));
      std::memcpy(&bytes[at], &v, 4);
    }  // else: the valid datagram
    MsrData msr{};
    const DecodeError e = decodeMeasurement(bytes, msr);
    CmdData cmd{};
    (void)decodeCommand(bytes, cmd);
    if (e != DecodeError::kOk) continue;
    ++accepted;
    ASSERT_EQ(bytes.size(), kMsrSize);
    ASSERT_EQ(std::memcmp(&msr, bytes.data(), kMsrSize), 0);
    const DriverInput in{host_us, &msr};
    step(params, in, state, out);
    ++stepped;
    for (int j = 0; j < kNumJoints; ++j) {
      const double q = static_cast<double>(out.answer.cmd.jnt_pos[j]);
      ASSERT_TRUE(std::isfinite(q)) << i;
      // Commanded (following) answers stay within the limits; mirrored ones repeat the KRC.
      if (out.hold_reason == HoldReason::kNone) {
        ASSERT_GE(q, params.lower(j) + params.limit_margin - 1e-6) << i;
        ASSERT_LE(q, params.upper(j) - params.limit_margin + 1e-6) << i;
      }
    }
  }
  // The corpus exercises both sides.
  EXPECT_GT(accepted, 20000);
  EXPECT_LT(accepted, 200000);
  EXPECT_EQ(stepped, accepted);
  EXPECT_GT(state.counters.datagrams_implausible, 0);
}

}  // namespace
}  // namespace kitt::fri
