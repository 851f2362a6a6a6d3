// kitt-fri per-datagram cost against the 1 ms FRI cycle.
// - BM_FriDecodeStep: decodeMeasurement + driver step + encodeCommand (no I/O).
// - BM_FriRoundTrip: a fake KRC socket sends a measurement datagram over loopback UDP, the node
//   receives, decodes, steps, answers and publishes LWR_STATUS (memq://, with a subscriber),
//   and the fake KRC reads the answer. Reports the median and p99.9 of the round trip in µs and
//   p99.9 as a fraction of the 1 ms cycle (counters median_us, p999_us, max_us, p999_of_cycle).

#include <benchmark/benchmark.h>
#include <lcm/lcm-cpp.hpp>
#include <time.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "kitt/core/channels.hpp"
#include "kitt/fri/driver.hpp"
#include "kitt/fri/fri_node.hpp"
#include "kitt/fri/udp.hpp"

namespace kitt::fri {
namespace {

int64_t nowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

MsrData measurement(uint16_t seq, double t) {
  MsrData m{};
  stampMeasurementHeader(m, seq, 0);
  m.intf.timestamp = static_cast<float>(t);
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

DriverParams params() {
  const auto model = core::KinematicModel::fromUrdfFile(
      std::string(KITT_SOURCE_DIR) + "/robots/lwr4plus.urdf", "link_0", "link_7");
  return DriverParams::fromModel(model);
}

void BM_FriDecodeStep(benchmark::State& bench) {
  const DriverParams p = params();
  DriverState state;
  DriverOutput out;
  std::vector<uint8_t> bytes(kMsrSize);
  std::array<uint8_t, kCmdSize> tx{};
  uint16_t seq = 0;
  double t = 1.0;
  int64_t host = 1'000'000;
  for (auto _ : bench) {
    MsrData m = measurement(++seq, t += 0.001);
    std::memcpy(bytes.data(), &m, kMsrSize);
    MsrData msr{};
    benchmark::DoNotOptimize(decodeMeasurement(bytes, msr));
    const DriverInput in{host += 1000, &msr};
    step(p, in, state, out);
    encodeCommand(out.answer, tx);
    benchmark::DoNotOptimize(tx.data());
  }
}
BENCHMARK(BM_FriDecodeStep);

class StatusSink {
 public:
  explicit StatusSink(lcm::LCM& lcm) { lcm.subscribe(channels::kLwrStatus, &StatusSink::on, this); }
  int64_t count = 0;

 private:
  void on(const lcm::ReceiveBuffer*, const std::string&) { ++count; }
};

void BM_FriRoundTrip(benchmark::State& bench) {
  lcm::LCM lcm("memq://");
  StatusSink sink(lcm);
  NodeConfig config;
  config.bind_address = "127.0.0.1";
  config.port = 0;
  FriNode node(lcm, params(), config);
  UdpSocket krc("127.0.0.1", 0);
  const Endpoint driver = Endpoint::make("127.0.0.1", node.port());
  std::array<uint8_t, 2048> rx{};
  std::vector<uint8_t> bytes(kMsrSize);
  std::vector<double> samples;
  samples.reserve(1 << 20);
  uint16_t seq = 0;
  double t = 1.0;
  for (auto _ : bench) {
    MsrData m = measurement(++seq, t += 0.001);
    std::memcpy(bytes.data(), &m, kMsrSize);
    const int64_t t0 = nowNs();
    krc.send(bytes, driver);
    node.spinOnce(100);
    Endpoint from;
    while (krc.receive(rx, from) < 0) krc.wait(100);
    samples.push_back(static_cast<double>(nowNs() - t0) * 1e-3);
  }
  std::sort(samples.begin(), samples.end());
  auto pct = [&](double q) {
    return samples[std::min(samples.size() - 1, static_cast<size_t>(q * static_cast<double>(samples.size())))];
  };
  bench.counters["median_us"] = pct(0.5);
  bench.counters["p999_us"] = pct(0.999);
  bench.counters["max_us"] = samples.back();
  bench.counters["p999_of_cycle"] = pct(0.999) / 1000.0;
  bench.counters["published"] = static_cast<double>(sink.count);
}
BENCHMARK(BM_FriRoundTrip)->Iterations(50000)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace kitt::fri

BENCHMARK_MAIN();
