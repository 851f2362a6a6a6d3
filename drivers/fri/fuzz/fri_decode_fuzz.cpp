// libFuzzer target for the FRI datagram decoders. Each input is decoded as it is, and also XORed
// onto a valid measurement and a valid command datagram, so the fuzzer reaches every validation
// step without a seed corpus. Invariant: a datagram that decodes re-encodes to the same bytes.
//
// Build: cmake -DKITT_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++ (or the g++ build's clang side build,
// see drivers/fri/README.md); run: fri_decode_fuzz -max_total_time=60

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <span>

#include "kitt/fri/protocol.hpp"

namespace {

using namespace kitt::fri;

MsrData validMeasurement() {
  MsrData m{};
  stampMeasurementHeader(m, 1, 0);
  m.intf.state = 1;
  m.intf.quality = 3;
  m.intf.desired_msr_sample_time = 0.001f;
  m.intf.desired_cmd_sample_time = 0.001f;
  m.intf.safety_limits = 1.0f;
  m.robot.control = 1;
  return m;
}

void check(bool ok) {
  if (!ok) std::abort();
}

void decodeBoth(std::span<const uint8_t> bytes) {
  MsrData msr{};
  if (decodeMeasurement(bytes, msr) == DecodeError::kOk) {
    uint8_t again[kMsrSize];
    encodeMeasurement(msr, std::span<uint8_t, kMsrSize>(again, kMsrSize));
    check(bytes.size() == kMsrSize && std::memcmp(again, bytes.data(), kMsrSize) == 0);
    check(toState(msr.intf.state) != State::kInvalid);
    check(toQuality(msr.intf.quality) != Quality::kInvalid);
  }
  CmdData cmd{};
  if (decodeCommand(bytes, cmd) == DecodeError::kOk) {
    uint8_t again[kCmdSize];
    encodeCommand(cmd, std::span<uint8_t, kCmdSize>(again, kCmdSize));
    check(bytes.size() == kCmdSize && std::memcmp(again, bytes.data(), kCmdSize) == 0);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  decodeBoth(std::span<const uint8_t>(data, size));
  // Overlay on valid datagrams (the input's length picks the datagram length too).
  static const MsrData kMsr = validMeasurement();
  uint8_t msr[kMsrSize + 8];
  std::memcpy(msr, &kMsr, kMsrSize);
  std::memset(msr + kMsrSize, 0, 8);
  for (size_t i = 0; i < size && i < sizeof(msr); ++i) msr[i] ^= data[i];
  const size_t msr_len = size == 0 ? kMsrSize : kMsrSize - 8 + (size % 17);
  decodeBoth(std::span<const uint8_t>(msr, msr_len > sizeof(msr) ? sizeof(msr) : msr_len));
  CmdData c{};
  stampCommandHeader(c, 1, 1);
  uint8_t cmd[kCmdSize];
  std::memcpy(cmd, &c, kCmdSize);
  for (size_t i = 0; i < size && i < kCmdSize; ++i) cmd[i] ^= data[i];
  decodeBoth(std::span<const uint8_t>(cmd, kCmdSize));
  return 0;
}
