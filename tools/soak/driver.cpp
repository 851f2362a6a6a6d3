#include "driver.hpp"

#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "kitt/codec/teach_reply.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/harness/bus_monitor.hpp"
#include "kitt/harness/child.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/learner_status_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/ttc_status_t.hpp"
#include "probe.hpp"

namespace kitt::soak {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using harness::Child;

namespace {

constexpr const char* kPrimitive = "ee";
// The task's grasp position G (scenarios/robot_task.yaml: the flange at home) and the paper's
// new release position, the ends of the taught motion, m.
constexpr double kGrasp[3] = {-0.45, -0.20, 0.05};
constexpr double kRelease[3] = {-0.50, 0.006, 0.027};
constexpr double kDemoDuration = 4.0;  // s
constexpr double kDemoPeriod = 0.01;   // s
constexpr double kPushStart = 1.0;     // s into the run
constexpr double kPushForce = 8.0;     // N, between fi = 5 N and fs = 15 N
constexpr double kPushDuration = 1.0;  // s
constexpr double kCorrection = 0.01;   // m, injected refinements

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The probes end by themselves at the end of the window; every other child runs until stopped.
bool isProbe(const Child& c) { return c.name() == "probe" || c.name() == "timer-probe"; }

std::vector<double> loadAverage() {
  std::ifstream in("/proc/loadavg");
  double a = 0, b = 0, c = 0;
  in >> a >> b >> c;
  return {a, b, c};
}

// utime + stime of a process, s.
double cpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(in, line)) return -1.0;
  const auto close = line.rfind(')');
  if (close == std::string::npos) return -1.0;
  std::istringstream rest(line.substr(close + 2));
  std::string field;
  double utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stod(field);
    if (i == 15) stime = std::stod(field);
  }
  return (utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
}

// What the driver sees on the bus (the harness's monitor, without the 1 kHz channels) and what
// the result needs from it.
class Bus {
 public:
  explicit Bus(lcm::LCM& lcm)
      : monitor_(lcm, harness::BusMonitor::kTtc | harness::BusMonitor::kPrimitives |
                          harness::BusMonitor::kLearner | harness::BusMonitor::kDemonstrations) {
    monitor_.on_primitive = [this](const kitt::primitive_t& p) {
      if (p.name != kPrimitive || p.version <= version) return;
      version = p.version;
      primitive = p;
    };
    monitor_.on_learner = [this](const kitt::learner_status_t& m) {
      for (const auto& p : m.primitives) {
        if (p.name != kPrimitive) continue;
        if (p.errors > learner_errors) last_learner_error = p.last_error;
        learner_errors = p.errors;
        if (m.event.find(" -> v") != std::string::npos) {  // "fitted ... -> vN", "refined ... -> vN"
          update_seconds.push_back(p.last_update_duration);
        }
      }
    };
    monitor_.on_demonstration = [this](const kitt::demonstration_t& d) {
      if (d.source != "soak") ++controller_demos;
    };
  }

  bool sawController() const { return monitor_.ttcs > 0; }
  bool sawLearner() const { return monitor_.learner_statuses > 0; }
  /// The last TTC_STATUS.
  const kitt::ttc_status_t& ttc() const { return monitor_.ttc; }

  int version = 0;
  kitt::primitive_t primitive;  // newest "ee"
  int learner_errors = 0;
  std::string last_learner_error;
  std::vector<double> update_seconds;
  int controller_demos = 0;

 private:
  harness::BusMonitor monitor_;
};

class Driver {
 public:
  Driver(const SoakOptions& o) : o_(o), lcm_(o.lcm_url), bus_(lcm_) {
    if (!lcm_.good()) throw std::runtime_error("cannot open the LCM bus " + o.lcm_url);
  }

  nlohmann::json run();

 private:
  Child& start(const std::string& name, std::vector<std::string> argv) {
    auto child = std::make_unique<Child>();
    harness::ChildOptions options;
    options.append_log = true;
    child->start(name, argv, (fs::path(o_.run_dir) / (name + ".log")).string(), options);
    children_.push_back(std::move(child));
    return *children_.back();
  }

  void checkChildren(const std::string& during) {
    for (auto& c : children_) {
      if (isProbe(*c)) continue;
      if (!c->running()) {
        throw std::runtime_error(c->name() + " ended (" + c->describeExit() + ") during " + during +
                                 "; its log: " + c->logPath());
      }
    }
  }

  // Dispatch messages until done() holds; throws after timeout_s or when a process died.
  template <typename Done>
  void waitFor(Done done, double timeout_s, const std::string& what) {
    const auto t0 = Clock::now();
    while (!done()) {
      checkChildren(what);
      if (secondsSince(t0) > timeout_s) {
        throw std::runtime_error("timeout after " + std::to_string(timeout_s) + " s waiting for " +
                                 what);
      }
      lcm_.handleTimeout(10);
    }
  }

  int32_t command(int8_t cmd, const std::vector<std::pair<std::string, double>>& params = {}) {
    const kitt::teach_command_t m =
        codec::makeCommand(cmd, kPrimitive, params, ++sequence_, realtimeUs());
    lcm_.publish(channels::kTeachCommand, &m);
    return m.sequence;
  }

  void publishDemo(const std::vector<double>& t, const std::vector<std::array<double, 3>>& x,
                   int8_t kind, int32_t base_version, double correction_start) {
    kitt::demonstration_t d;
    d.utime = realtimeUs();
    d.id = "soak-" + std::to_string(++demo_count_);
    d.primitive = kPrimitive;
    d.kind = kind;
    d.base_version = base_version;
    d.source = "soak";
    d.point_in_link[0] = d.point_in_link[1] = d.point_in_link[2] = 0.0;
    d.correction_start = correction_start;
    d.sample_period = kDemoPeriod;
    d.num_samples = static_cast<int32_t>(t.size());
    d.num_dims = 3;
    d.dim_names = {"x", "y", "z"};
    d.t = t;
    d.position.resize(x.size());
    for (size_t k = 0; k < x.size(); ++k) d.position[k] = {x[k][0], x[k][1], x[k][2]};
    lcm_.publish(channels::kDemonstration, &d);
  }

  // Five seeded pick-and-place demonstrations G -> release with a 6 cm lift.
  void teach() {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> warp(-0.2, 0.2), end(-0.003, 0.003);
    std::normal_distribution<double> noise(0.0, 0.0003);
    const int n = static_cast<int>(std::lround(kDemoDuration / kDemoPeriod)) + 1;
    for (int k = 0; k < 5; ++k) {
      const double a = warp(rng);
      const double off[3] = {end(rng), end(rng), end(rng)};
      std::vector<double> t(static_cast<size_t>(n));
      std::vector<std::array<double, 3>> x(static_cast<size_t>(n));
      for (int j = 0; j < n; ++j) {
        const double tau = static_cast<double>(j) / (n - 1);
        const double u = smoothstep(tau + a * std::sin(std::numbers::pi * tau) / std::numbers::pi);
        t[static_cast<size_t>(j)] = j * kDemoPeriod;
        for (int d = 0; d < 3; ++d) {
          x[static_cast<size_t>(j)][static_cast<size_t>(d)] =
              kGrasp[d] + u * (kRelease[d] + off[d] - kGrasp[d]) + noise(rng);
        }
        x[static_cast<size_t>(j)][2] += 0.06 * std::sin(std::numbers::pi * u);
      }
      publishDemo(t, x, kitt::demonstration_t::KIND_BATCH, 0, 0.0);
    }
    command(kitt::teach_command_t::FIT);
  }

  // The newest reference with a lateral correction from 40 % of its duration on.
  void injectRefinement() {
    const kitt::primitive_t& p = bus_.primitive;
    if (p.num_samples < 2 || p.dim != 3) return;
    const double T = p.sample_period * (p.num_samples - 1);
    const double sign = (injected_ % 2 == 0) ? 1.0 : -1.0;
    std::vector<double> t(static_cast<size_t>(p.num_samples));
    std::vector<std::array<double, 3>> x(t.size());
    for (int k = 0; k < p.num_samples; ++k) {
      const double tk = k * p.sample_period;
      t[static_cast<size_t>(k)] = tk;
      const double s = smoothstep((tk / T - 0.4) / 0.2);
      const std::vector<double>& ref = p.position[static_cast<size_t>(k)];
      for (size_t d = 0; d < 3; ++d) x[static_cast<size_t>(k)][d] = ref[d];
      x[static_cast<size_t>(k)][1] += sign * kCorrection * s;
    }
    publishDemo(t, x, kitt::demonstration_t::KIND_REFINEMENT, p.version, 0.4 * T);
    ++injected_;
  }

  void push() {
    kitt::sim_push_t m;
    m.utime = realtimeUs();
    m.link = "link_7";
    m.point[0] = m.point[1] = m.point[2] = 0.0;
    m.force[0] = 0.0;
    m.force[1] = kPushForce;
    m.force[2] = 0.0;
    m.duration = kPushDuration;
    lcm_.publish(channels::kSimPush, &m);
    ++pushes_;
  }

  // EXECUTE -> (push) -> run ends -> HOME -> IDLE -> EXECUTE ...
  void stepCycle() {
    const double now = secondsSince(t_window_);
    switch (cycle_) {
      case Cycle::kSendExecute:
        exec_seq_ = command(kitt::teach_command_t::EXECUTE);
        cycle_ = Cycle::kWaitExecute;
        cycle_t_ = now;
        pushed_ = false;
        break;
      case Cycle::kWaitExecute:
        if (bus_.ttc().mode == kitt::ttc_status_t::MODE_EXECUTE) {
          cycle_ = Cycle::kRunning;
          ++executions_;
        } else if (bus_.ttc().last_command_sequence >= exec_seq_ || now - cycle_t_ > 2.0) {
          if (now - cycle_t_ > 0.5) cycle_ = Cycle::kSendExecute;  // rejected or lost: again
        }
        break;
      case Cycle::kRunning:
        if (!pushed_ && bus_.ttc().execution_time >= kPushStart) {
          push();
          pushed_ = true;
        }
        if (bus_.ttc().mode != kitt::ttc_status_t::MODE_EXECUTE) {
          home_seq_ = command(kitt::teach_command_t::HOME);
          cycle_ = Cycle::kWaitHome;
          cycle_t_ = now;
        }
        break;
      case Cycle::kWaitHome:
        if (bus_.ttc().last_command_sequence >= home_seq_ && bus_.ttc().mode == kitt::ttc_status_t::MODE_IDLE &&
            now - cycle_t_ > 0.1) {
          cycle_ = Cycle::kSendExecute;
        } else if (now - cycle_t_ > 1.0 && bus_.ttc().last_command_sequence < home_seq_) {
          home_seq_ = command(kitt::teach_command_t::HOME);
          cycle_t_ = now;
        }
        break;
    }
  }

  nlohmann::json memory();

  enum class Cycle { kSendExecute, kWaitExecute, kRunning, kWaitHome };
  SoakOptions o_;
  lcm::LCM lcm_;
  Bus bus_;
  std::vector<std::unique_ptr<Child>> children_;
  int32_t sequence_ = 0;
  int demo_count_ = 0;
  int injected_ = 0;
  int pushes_ = 0;
  int executions_ = 0;
  Cycle cycle_ = Cycle::kSendExecute;
  double cycle_t_ = 0.0;
  int32_t exec_seq_ = 0, home_seq_ = 0;
  bool pushed_ = false;
  Clock::time_point t_window_;
  std::map<std::string, std::vector<long>> rss_;
  std::map<std::string, double> cpu_start_, cpu_end_;
};

// The loop's status->command latency minus the bare timer loop's wake-up latency of the same
// window, per statistic, us: what kitt's processes and the bus add to the platform's floor (the
// loop holds two wake-ups, so a value can be below the floor's own; it is a figure, not a
// bound).
nlohmann::json addedLatency(const nlohmann::json& probe, const nlohmann::json& platform) {
  nlohmann::json j = nlohmann::json::object();
  const nlohmann::json& soak = probe["status_to_command_us"];
  const nlohmann::json& floor = platform["wakeup_latency_us"];
  for (const char* k : {"median", "p99", "p999", "max"}) {
    if (soak.contains(k) && floor.contains(k)) {
      j[k] = soak[k].get<double>() - floor[k].get<double>();
    }
  }
  j["what"] = "probe.status_to_command_us - platform.wakeup_latency_us, per statistic";
  return j;
}

nlohmann::json Driver::memory() {
  nlohmann::json j;
  for (const auto& [name, samples] : rss_) {
    nlohmann::json m;
    if (samples.empty()) continue;
    // Growth after the warm-up (the first 10 % of the window, at least one sample: the first
    // execution and refinement allocate their buffers), and over the whole window.
    const size_t warm = std::min(samples.size() - 1, std::max<size_t>(1, samples.size() / 10));
    m["start_kb"] = samples.front();
    m["after_warmup_kb"] = samples[warm];
    m["end_kb"] = samples.back();
    m["max_kb"] = *std::max_element(samples.begin(), samples.end());
    m["growth_kb"] = samples.back() - samples[warm];
    m["growth_from_start_kb"] = samples.back() - samples.front();
    // Least-squares slope over the 1 s samples, kB/min.
    const double n = static_cast<double>(samples.size());
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (size_t i = 0; i < samples.size(); ++i) {
      const double x = static_cast<double>(i), y = static_cast<double>(samples[i]);
      sx += x;
      sy += y;
      sxx += x * x;
      sxy += x * y;
    }
    const double den = n * sxx - sx * sx;
    m["slope_kb_per_min"] = den > 0 ? 60.0 * (n * sxy - sx * sy) / den : 0.0;
    m["samples_kb"] = samples;
    if (cpu_start_.count(name) && cpu_end_.count(name)) {
      m["cpu_s"] = cpu_end_[name] - cpu_start_[name];
    }
    j[name] = m;
  }
  return j;
}

nlohmann::json Driver::run() {
  fs::create_directories(fs::path(o_.run_dir) / "store");
  fs::remove(o_.out_path);  // a result there is this run's
  const std::string url = o_.lcm_url;
  const std::string src = o_.data_dir;
  const std::vector<double> load_start = loadAverage();
  start("kitt-logger", {o_.bin_dir + "/kitt-logger", "-q", "--lcm-url", url,
                        (fs::path(o_.run_dir) / "soak.lcmlog").string()});
  auto rt = [&](std::vector<std::string> argv) {
    if (o_.rt_priority > 0) {
      argv.insert(argv.begin(), {"chrt", "-f", std::to_string(o_.rt_priority)});
    }
    return argv;
  };
  start("kitt-controller", rt({o_.bin_dir + "/kitt-controller", "--lcm-url", url, "--config",
                               src + "/scenarios/controller_task.yaml"}));
  start("kitt-sim", rt({o_.bin_dir + "/kitt-sim", "--lcm-url", url, "--rate", "1", "--config",
                        src + "/scenarios/robot_task.yaml"}));
  waitFor([&] { return bus_.sawController(); }, 30.0, "start-up: controller answering the sim");
  // The learner after the controller listens (it republishes stored primitives at start).
  start("kitt-learner", {o_.bin_dir + "/kitt-learner", "--store",
                         (fs::path(o_.run_dir) / "store").string(), "--lcm-url", url});
  waitFor([&] { return bus_.sawLearner(); }, 30.0, "start-up: learner on the bus");
  command(kitt::teach_command_t::SET_PARAMS, {{"fi", 5.0}, {"fs", 15.0}, {"touch_targets", 0.0}});
  teach();
  waitFor([&] { return bus_.version >= 1; }, 60.0, "the batch fit of 'ee'");
  const int version_before = bus_.version;

  // The window: both probes measure the same duration_s from the same start (probe.hpp), far
  // enough ahead for both processes to be up.
  const int64_t window_start_us = realtimeUs() + 500'000;
  const std::string probe_out = (fs::path(o_.run_dir) / "probe.json").string();
  const std::vector<std::string> window = {"--duration", std::to_string(o_.duration_s),
                                           "--window-start", std::to_string(window_start_us)};
  auto probeArgv = [&](const char* kind, const std::string& out) {
    std::vector<std::string> argv = {o_.self_exe, kind, "--out", out, "--lcm-url", url};
    argv.insert(argv.end(), window.begin(), window.end());
    return argv;
  };
  Child& probe = start("probe", probeArgv("--probe", probe_out));
  // The platform's timer latency over the same window, at the same priority as sim and
  // controller (probe.hpp).
  const std::string timer_out = (fs::path(o_.run_dir) / "timer_probe.json").string();
  Child& timer = start("timer-probe", rt(probeArgv("--timer-probe", timer_out)));
  while (realtimeUs() < window_start_us) {
    checkChildren("the start of the soak window");
    lcm_.handleTimeout(5);
  }
  t_window_ = Clock::now();
  double next_sample = 0.0, next_refine = 0.5;
  bool first_sample = true;
  while (probe.running() || timer.running()) {
    checkChildren("the soak window");
    const double now = secondsSince(t_window_);
    if (now > o_.duration_s + 20.0) {
      throw std::runtime_error(std::string(probe.running() ? "the probe" : "the timer probe") +
                               " did not finish 20 s after the window");
    }
    if (now >= next_sample && now <= o_.duration_s + 0.2) {
      for (auto& c : children_) {
        if (isProbe(*c)) continue;
        rss_[c->name()].push_back(c->rssKb());
        const double cpu = cpuSeconds(c->pid());
        if (first_sample) cpu_start_[c->name()] = cpu;
        cpu_end_[c->name()] = cpu;
      }
      first_sample = false;
      next_sample += 1.0;
    }
    if (o_.refine_period_s > 0.0 && now >= next_refine && now < o_.duration_s) {
      injectRefinement();
      next_refine += o_.refine_period_s;
    }
    if (o_.execute && now < o_.duration_s) stepCycle();
    lcm_.handleTimeout(5);
  }
  const double window_wall = secondsSince(t_window_);
  const std::vector<double> load_end = loadAverage();
  for (const Child* p : {&probe, &timer}) {
    if (!p->endedCleanly()) {
      throw std::runtime_error(p->name() + " failed (" + p->describeExit() + "); its log: " +
                               p->logPath());
    }
  }
  // Let the last refinements land, then stop everything (the logger last).
  command(kitt::teach_command_t::STOP);
  const auto settle = Clock::now();
  while (secondsSince(settle) < 0.3) lcm_.handleTimeout(10);
  nlohmann::json exits;
  for (const char* name : {"kitt-learner", "kitt-controller", "kitt-sim", "kitt-logger"}) {
    for (auto& c : children_) {
      if (c->name() == name) {
        c->stop(5.0);
        exits[name] = c->describeExit();
      }
    }
  }
  bool clean = true;
  for (auto& c : children_) clean = clean && c->endedCleanly();

  nlohmann::json probe_result, timer_result;
  {
    std::ifstream in(probe_out);
    probe_result = nlohmann::json::parse(in);
    std::ifstream in_timer(timer_out);
    timer_result = nlohmann::json::parse(in_timer);
  }
  nlohmann::json r;
  r["name"] = o_.name;
  nlohmann::json ctx;
  ctx["date"] = [] {
    const std::time_t now = std::time(nullptr);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", std::localtime(&now));
    return std::string(buf);
  }();
  ctx["duration_s"] = o_.duration_s;
  ctx["window_wall_s"] = window_wall;
  ctx["cpus"] = static_cast<int>(::sysconf(_SC_NPROCESSORS_ONLN));
  ctx["load_average_start"] = load_start;
  ctx["load_average_end"] = load_end;
  ctx["lcm_url"] = url;
  ctx["run_dir"] = o_.run_dir;
  ctx["sim"] = "kitt-sim --rate 1 (wall-clock 1 kHz, not lockstep)";
  ctx["scheduling"] = o_.rt_priority > 0
                          ? "kitt-sim and kitt-controller SCHED_FIFO " +
                                std::to_string(o_.rt_priority) + ", others CFS"
                          : "all processes CFS (default scheduler)";
  r["context"] = ctx;
  r["probe"] = probe_result;
  r["platform"] = timer_result;
  r["added_latency_us"] = addedLatency(probe_result, timer_result);
  nlohmann::json w;
  w["executions"] = executions_;
  w["pushes"] = pushes_;
  w["refinements_injected"] = injected_;
  w["controller_demonstrations"] = bus_.controller_demos;
  w["primitive_version_at_start"] = version_before;
  w["primitive_version_at_end"] = bus_.version;
  w["learner_updates"] = bus_.version - version_before;
  std::vector<double> updates = bus_.update_seconds;
  w["learner_update_s"] = distribution(updates);
  w["learner_errors"] = bus_.learner_errors;
  w["learner_last_error"] = bus_.last_learner_error;
  r["workload"] = w;
  r["memory"] = memory();
  r["exits"] = exits;
  r["exits_clean"] = clean;
  // Targets (60 s soak): no command later than the cycle, p99.9 <= 500 us, memory flat
  // (growth after the warm-up below 1 MiB or 1 % of the RSS, whichever is larger).
  nlohmann::json v;
  const int64_t late = probe_result.value("commands_later_than_1ms", int64_t{-1});
  const int64_t missing = probe_result.value("commands_missing", int64_t{-1});
  const double p999 = probe_result["status_to_command_us"].value("p999", 1e9);
  bool flat = true;
  for (auto& [name, m] : r["memory"].items()) {
    const long start_kb = m["start_kb"].get<long>(), growth = m["growth_kb"].get<long>();
    flat = flat && growth <= std::max(1024L, start_kb / 100);
  }
  v["no_command_later_than_1ms"] = late == 0 && missing == 0;
  v["p999_within_500us"] = p999 <= 500.0;
  v["memory_flat"] = flat;
  r["targets"] = v;
  std::ofstream out(o_.out_path);
  out << r.dump(1) << "\n";
  if (!out) throw std::runtime_error("cannot write " + o_.out_path);
  if (!clean) {
    throw std::runtime_error("a process did not stop cleanly: " + exits.dump() +
                             " (result written to " + o_.out_path + ")");
  }
  return r;
}

}  // namespace

nlohmann::json runSoak(const SoakOptions& options) {
  try {
    Driver d(options);
    return d.run();
  } catch (const std::exception& e) {
    // The result names what failed, so the merged results hold the soak either way (a result
    // written before a later failure is kept).
    nlohmann::json r;
    {
      std::ifstream in(options.out_path);
      if (in) r = nlohmann::json::parse(in, nullptr, false);
    }
    if (!r.is_object()) r = nlohmann::json{{"name", options.name}};
    r["error"] = e.what();
    std::ofstream out(options.out_path);
    out << r.dump(1) << "\n";
    throw;
  }
}

std::string summary(const nlohmann::json& r) {
  const auto& p = r["probe"];
  const auto& l = p["status_to_command_us"];
  char buf[2048];
  std::snprintf(
      buf, sizeof buf,
      "%s: %.0f s window, %s, load %.1f -> %.1f on %d CPUs\n"
      "  status->command latency (us): median %.0f, p99 %.0f, p99.9 %.0f, max %.0f over %lld "
      "commands\n"
      "  commands later than 1 ms: %lld, missing: %lld, statuses lost: %lld; controller "
      "overruns: %lld, step time p99.9 %.1f us, max %.1f us\n"
      "  sim period (us): median %.0f, p99.9 %.0f, max %.0f; sim stale commands %lld, holds "
      "%lld\n"
      "  workload: %d executions, %d pushes, %d injected refinements, %d learner updates "
      "(v%d -> v%d), %d learner errors\n",
      r["name"].get<std::string>().c_str(), r["context"]["window_wall_s"].get<double>(),
      r["context"]["scheduling"].get<std::string>().c_str(),
      r["context"]["load_average_start"][0].get<double>(),
      r["context"]["load_average_end"][0].get<double>(), r["context"]["cpus"].get<int>(),
      l.value("median", -1.0), l.value("p99", -1.0), l.value("p999", -1.0), l.value("max", -1.0),
      static_cast<long long>(l.value("count", int64_t{0})),
      static_cast<long long>(p.value("commands_later_than_1ms", int64_t{-1})),
      static_cast<long long>(p.value("commands_missing", int64_t{-1})),
      static_cast<long long>(p.value("statuses_lost", int64_t{-1})),
      static_cast<long long>(p["controller"].value("overruns", int64_t{-1})),
      p["controller"]["step_time_us"].value("p999", -1.0),
      p["controller"]["step_time_us"].value("max", -1.0),
      p["status_period_us"].value("median", -1.0),
      p["status_period_us"].value("p999", -1.0), p["status_period_us"].value("max", -1.0),
      static_cast<long long>(p["sim"].value("commands_stale", int64_t{-1})),
      static_cast<long long>(p["sim"].value("hold_events", int64_t{-1})),
      r["workload"]["executions"].get<int>(), r["workload"]["pushes"].get<int>(),
      r["workload"]["refinements_injected"].get<int>(), r["workload"]["learner_updates"].get<int>(),
      r["workload"]["primitive_version_at_start"].get<int>(),
      r["workload"]["primitive_version_at_end"].get<int>(),
      r["workload"]["learner_errors"].get<int>());
  std::string s = buf;
  if (r.contains("platform")) {
    const auto& w = r["platform"]["wakeup_latency_us"];
    std::snprintf(buf, sizeof buf,
                  "  platform (a bare 1 kHz timer loop, same priority): wake-up latency (us) "
                  "median %.0f, p99 %.0f, p99.9 %.0f, max %.0f; over 250 us: %lld, over 1 ms: "
                  "%lld\n",
                  w.value("median", -1.0), w.value("p99", -1.0), w.value("p999", -1.0),
                  w.value("max", -1.0),
                  static_cast<long long>(r["platform"].value("over_250us", int64_t{-1})),
                  static_cast<long long>(r["platform"].value("over_1000us", int64_t{-1})));
    s += buf;
  }
  if (r.contains("added_latency_us")) {
    const auto& a = r["added_latency_us"];
    std::snprintf(buf, sizeof buf,
                  "  added to the platform's floor (soak - timer loop, us): median %.0f, p99 %.0f, "
                  "p99.9 %.0f, max %.0f\n",
                  a.value("median", -1.0), a.value("p99", -1.0), a.value("p999", -1.0),
                  a.value("max", -1.0));
    s += buf;
  }
  s += "  memory (kB, start -> after warm-up -> end):";
  for (const auto& [name, m] : r["memory"].items()) {
    s += " " + name + " " + std::to_string(m["start_kb"].get<long>()) + " -> " +
         std::to_string(m["after_warmup_kb"].get<long>()) + " -> " +
         std::to_string(m["end_kb"].get<long>());
  }
  s += "\n  targets: no command later than 1 ms: ";
  s += r["targets"]["no_command_later_than_1ms"].get<bool>() ? "met" : "MISSED";
  s += "; p99.9 <= 500 us: ";
  s += r["targets"]["p999_within_500us"].get<bool>() ? "met" : "MISSED";
  s += "; memory flat: ";
  s += r["targets"]["memory_flat"].get<bool>() ? "met" : "MISSED";
  s += "\n";
  return s;
}

}  // namespace kitt::soak
