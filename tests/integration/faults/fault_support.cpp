#include "fault_support.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "kitt/codec/teach_reply.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/sim_push_t.hpp"

namespace kitt::faults {

namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

RoundTrip runRoundTrip(lcm::LCM& lcm, BusMonitor& bus, const std::function<bool()>& abort,
                       const std::function<void()>& each, double step_timeout_s) {
  RoundTrip r;
  const auto t0 = Clock::now();
  auto wait = [&](const std::function<bool()>& done, const std::string& what) {
    if (waitFor(lcm, done, step_timeout_s, abort, each)) return true;
    r.failed = what;
    return false;
  };
  using T = kitt::ttc_status_t;
  // Past the sim's start guard, with the controller and the learner on the bus.
  if (!wait([&] { return bus.status.utime > 300'000 && bus.ttcs > 0 && bus.learner_statuses > 0; },
            "start-up (LWR_STATUS past 0.3 s, TTC_STATUS, LEARNER_STATUS)")) {
    return r;
  }
  const double start[3] = {bus.ttc.ee_position_measured[0], bus.ttc.ee_position_measured[1],
                           bus.ttc.ee_position_measured[2]};
  // TTC_STATUS every 10th step instead of every step: half the bus load (every process reads
  // every message of the multicast group).
  sendCommand(lcm, 1, kitt::teach_command_t::SET_PARAMS, "", {{"status_decimation", 10}});
  // UDP multicast may drop a message under load: the operator's messages are sent again until
  // the learner reports them (it ignores a demonstration id it already stored).
  auto resend = [&](const std::function<void()>& send, const std::function<bool()>& done,
                    const std::string& what) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(step_timeout_s);
    while (Clock::now() < deadline) {
      send();
      if (waitFor(lcm, done, 3.0, abort, each)) return true;
      if (abort && abort()) break;
    }
    r.failed = what;
    return false;
  };
  if (!resend([&] {
        for (int k = 0; k < 5; ++k) {
          const kitt::demonstration_t d =
              batchDemonstration("batch-" + std::to_string(k), k, 400, start);
          lcm.publish(channels::kDemonstration, &d);
        }
      }, [&] { return bus.learnerSaid("(5 stored)"); }, "five batch demonstrations stored")) {
    return r;
  }
  if (!resend([&] { sendCommand(lcm, 2, kitt::teach_command_t::FIT, "ee"); },
              [&] {
                return bus.learnerSaid("fit ee queued") || bus.learnerQueue("ee") > 0 ||
                       bus.learnerVersion("ee") > 0 || bus.primitiveVersion("ee") > 0;
              },
              "FIT queued by the learner")) {
    return r;
  }
  if (!wait([&] { return bus.primitiveVersion("ee") >= 1; }, "PRIMITIVE ee v1 after FIT")) return r;
  for (const auto& p : bus.primitives) {
    if (p.name == "ee" && p.version == 1) r.v1 = p;
  }

  // Executes v1; pushes the flange from 0.8 s of the run on for 1 s.
  if (!resend([&] { sendCommand(lcm, 3, kitt::teach_command_t::EXECUTE, "ee"); },
              [&] { return bus.ttc.mode == T::MODE_EXECUTE && bus.ttc.primitive_version == 1; },
              "EXECUTE of v1")) {
    return r;
  }
  if (!wait([&] { return bus.ttc.mode == T::MODE_EXECUTE && bus.ttc.execution_time > 0.8; },
            "0.8 s into the execution of v1")) {
    return r;
  }
  kitt::sim_push_t push{};
  push.utime = bus.status.utime;
  push.link = "link_7";
  push.point[0] = push.point[1] = push.point[2] = 0.0;
  push.force[0] = 0.0;
  push.force[1] = -25.0;
  push.force[2] = 0.0;
  push.duration = 1.0;
  const size_t demos_before = bus.demonstrations.size();
  // The controller feels it within a few ms (f > fi = 5 N); else the push was lost: again.
  for (int attempt = 0; attempt < 3 && bus.ttc.force_norm < 5.0; ++attempt) {
    lcm.publish(channels::kSimPush, &push);
    waitFor(lcm, [&] { return bus.ttc.force_norm >= 5.0 || bus.ttc.mode != T::MODE_EXECUTE; },
            0.5, abort, each);
  }
  if (!wait([&] {
        if (bus.ttc.mode == T::MODE_EXECUTE && r.v1.num_samples > 0) {
          const auto k = static_cast<size_t>(std::clamp<long>(
              std::lround(bus.ttc.execution_time / r.v1.sample_period), 0, r.v1.num_samples - 1));
          double d2 = 0.0;
          for (size_t d = 0; d < 3; ++d) {
            const double e = bus.ttc.ee_position_measured[d] - r.v1.position[k][d];
            d2 += e * e;
          }
          r.push_displacement = std::max(r.push_displacement, std::sqrt(d2));
        }
        return bus.ttc.mode != T::MODE_EXECUTE;
      }, "end of the corrected execution")) {
    return r;
  }
  // The controller's REFINEMENT, as this monitor saw it; the learner says it stored it.
  if (!wait([&] { return bus.learnerSaid("stored refinement ee-"); },
            "the controller's REFINEMENT stored by the learner")) {
    return r;
  }
  for (size_t i = demos_before; i < bus.demonstrations.size(); ++i) {
    if (bus.demonstrations[i].kind == kitt::demonstration_t::KIND_REFINEMENT) {
      r.refinement = bus.demonstrations[i];
    }
  }
  if (!wait([&] { return bus.primitiveVersion("ee") >= 2; }, "PRIMITIVE ee v2 after the refinement")) {
    return r;
  }
  for (const auto& p : bus.primitives) {
    if (p.name == "ee" && p.version == 2) r.v2 = p;
  }

  // The controller takes v2: the next execution runs it to the end.
  if (!resend([&] { sendCommand(lcm, 4, kitt::teach_command_t::EXECUTE, "ee"); },
              [&] { return bus.ttc.mode == T::MODE_EXECUTE; }, "EXECUTE of v2")) {
    return r;
  }
  r.executed_version = bus.ttc.primitive_version;
  if (!wait([&] { return bus.ttc.mode == T::MODE_IDLE; }, "end of the execution of v2")) return r;
  r.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

void sendCommand(lcm::LCM& lcm, int32_t sequence, int8_t command, const std::string& primitive,
                 const std::vector<std::pair<std::string, double>>& params) {
  const kitt::teach_command_t m = codec::makeCommand(command, primitive, params, sequence, 0);
  lcm.publish(channels::kTeachCommand, &m);
}

kitt::primitive_t linePrimitive(const std::string& name, int version, const double (&from)[3],
                                const double (&to)[3], double duration, double period) {
  kitt::primitive_t p{};
  p.utime = 0;
  p.name = name;
  p.version = version;
  p.num_states = 0;
  p.num_mixtures = 0;
  p.dim = 3;
  p.num_transitions = 0;
  p.num_gaussians = 0;
  p.cov_size = 0;
  p.duration = duration;
  p.log_likelihood = 0.0;
  p.generation_method = "line";
  p.sample_period = period;
  p.num_samples = static_cast<int32_t>(std::lround(duration / period)) + 1;
  for (int k = 0; k < p.num_samples; ++k) {
    const double u = std::min(1.0, k * period / duration);
    const double s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    const double s_dot = 30.0 * u * u * (1.0 - u) * (1.0 - u) / duration;
    std::vector<double> x(3), v(3);
    for (int d = 0; d < 3; ++d) {
      x[static_cast<size_t>(d)] = from[d] + s * (to[d] - from[d]);
      v[static_cast<size_t>(d)] = s_dot * (to[d] - from[d]);
    }
    p.position.push_back(x);
    p.velocity.push_back(v);
  }
  return p;
}

namespace {
kitt::demonstration_t demonstrationHeader(const std::string& id, int8_t kind) {
  kitt::demonstration_t m{};
  m.utime = 1;
  m.id = id;
  m.primitive = "ee";
  m.kind = kind;
  m.base_version = 0;
  m.source = "kitt fault tests";
  m.correction_start = -1.0;
  m.sample_period = 0.01;
  m.num_samples = 0;
  m.num_dims = 3;
  m.dim_names = {"x", "y", "z"};
  return m;
}
}  // namespace

kitt::demonstration_t batchDemonstration(const std::string& id, int k, int samples,
                                         const double (&start)[3]) {
  kitt::demonstration_t m = demonstrationHeader(id, kitt::demonstration_t::KIND_BATCH);
  m.num_samples = samples;
  for (int j = 0; j < samples; ++j) {
    const double u = static_cast<double>(j) / (samples - 1);
    const double s = u * u * (3.0 - 2.0 * u);
    m.t.push_back(0.01 * j);
    m.position.push_back({start[0] + 0.002 * k - 0.03 * s, start[1] + 0.15 * s,
                          start[2] + 0.08 * std::sin(3.14159265358979 * s)});
  }
  return m;
}

kitt::demonstration_t refinementOf(const kitt::primitive_t& p, const std::string& id, double dy,
                                   double correction_start) {
  kitt::demonstration_t m = demonstrationHeader(id, kitt::demonstration_t::KIND_REFINEMENT);
  m.base_version = p.version;
  m.correction_start = correction_start;
  m.sample_period = p.sample_period;
  m.num_samples = p.num_samples;
  for (int k = 0; k < p.num_samples; ++k) {
    const double t = k * p.sample_period;
    const double u = std::clamp((t - correction_start) / 2.0, 0.0, 1.0);
    std::vector<double> x = p.position[static_cast<size_t>(k)];
    x[1] += dy * u * u * (3.0 - 2.0 * u);
    m.t.push_back(t);
    m.position.push_back(x);
  }
  return m;
}

int countFiles(const std::filesystem::path& dir, const std::string& suffix) {
  int n = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    n += name.size() >= suffix.size() &&
         name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
  }
  return n;
}

int countTemporaries(const std::filesystem::path& root) {
  int n = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root, ec)) {
    n += e.path().filename().string().find(".tmp-") != std::string::npos ? 1 : 0;
  }
  return n;
}

std::string freshTempDir(const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path p = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

}  // namespace kitt::faults
