// kitt-console's cost (bench/README.md): the CPU share of the kitt-console process while it
// streams a 1 kHz bus (LWR_STATUS, LWR_COMMAND and TTC_STATUS, 1 kHz each, as kitt-sim and
// kitt-controller publish them) to two WebSocket clients, against the 5 % of one core.
// The console runs as a child process on udpm in a private network namespace (root); its CPU
// time is read from /proc (user + system, every thread) over the measured window; the publisher
// and the clients are this process's and not counted.
// BM_ControllerStepWithConsole: the real kitt-sim (--rate 1) and kitt-controller on that bus;
// the controller's step time (TTC_STATUS step_time_ns, every step) in alternating windows with
// and without kitt-console streaming the bus to two WebSocket clients, in the same run.

#include <benchmark/benchmark.h>
#include <civetweb.h>
#include <dirent.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <iomanip>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "kitt/harness/child.hpp"
#include "kitt/harness/netns.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/ttc_status_t.hpp"

namespace {

constexpr int kPort = 8799;
constexpr int kJoints = 7;
constexpr double kWarmup_s = 2.0;
constexpr double kLagBound_ms = 100.0;  // the follow bound: a console that lags more fails

double windowSeconds() {
  const char* v = std::getenv("KITT_CONSOLE_BENCH_SECONDS");
  return v != nullptr ? std::max(1.0, std::atof(v)) : 10.0;
}

// CPU seconds (user + system) in a /proc/.../stat file; -1 when unreadable.
double cpuSeconds(const std::string& stat_path) {
  std::ifstream in(stat_path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t close = text.rfind(')');  // after the command name, which may hold spaces
  if (close == std::string::npos) return -1.0;
  std::istringstream fields(text.substr(close + 2));
  std::string f;
  unsigned long long utime = 0, stime = 0;
  for (int k = 3; k <= 15 && fields >> f; ++k) {
    if (k == 14) utime = std::stoull(f);
    if (k == 15) stime = std::stoull(f);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

// CPU seconds of every thread of @p pid, by thread id, with the thread's name.
struct ThreadCpu {
  std::string tid;
  std::string name;
  double seconds;
};
std::vector<ThreadCpu> threadSeconds(pid_t pid) {
  std::vector<ThreadCpu> out;
  const std::string dir = "/proc/" + std::to_string(pid) + "/task";
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) return out;
  while (dirent* e = ::readdir(d)) {
    if (e->d_name[0] == '.') continue;
    const std::string task = dir + "/" + e->d_name;
    std::ifstream comm(task + "/comm");
    std::string name;
    std::getline(comm, name);
    out.push_back({e->d_name, name, cpuSeconds(task + "/stat")});
  }
  ::closedir(d);
  return out;
}

// GET /api/state (null when the console does not answer).
nlohmann::json apiState() {
  char error[256] = {0};
  mg_connection* c = mg_download("127.0.0.1", kPort, 0, error, sizeof(error),
                                 "GET /api/state HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n");
  if (c == nullptr) return nullptr;
  const mg_response_info* info = mg_get_response_info(c);
  std::string body;
  char buf[4096];
  int n = 0;
  while ((n = mg_read(c, buf, sizeof(buf))) > 0) body.append(buf, static_cast<size_t>(n));
  const bool ok = info != nullptr && info->status_code == 200;
  mg_close_connection(c);
  return ok ? nlohmann::json::parse(body, nullptr, false) : nlohmann::json();
}

// State messages the console took from the bus so far (-1 when it does not answer).
int64_t busStateMessages() {
  const nlohmann::json s = apiState();
  return s.is_object() ? s["counters"].value("bus_state_messages", int64_t{-1}) : -1;
}

struct Client {
  std::atomic<int64_t> messages{0};
};
int onWsData(mg_connection*, int bits, char*, size_t, void* user) {
  if ((bits & 0x0f) == MG_WEBSOCKET_OPCODE_TEXT) static_cast<Client*>(user)->messages.fetch_add(1);
  return 1;
}
void onWsClose(const mg_connection*, void*) {}

// Root and a private network namespace (once per process), or the reason to skip.
bool privateBus(benchmark::State& state) {
  if (::geteuid() != 0) {
    state.SkipWithError("needs root: the console runs on udpm in a private network namespace");
    return false;
  }
  static const bool netns = kitt::harness::enterPrivateNetwork();
  if (!netns) {
    state.SkipWithError("cannot enter a private network namespace");
    return false;
  }
  return true;
}

// kitt-console as a child process with two WebSocket clients taking its stream.
class StreamingConsole {
 public:
  ~StreamingConsole() { stop(); }
  /// Starts the console, waits until it answers (deadline) and connects the clients; false
  /// with the reason when it cannot.
  bool start(std::string& why) {
    mg_init_library(MG_FEATURES_WEBSOCKET);
    console_ = std::make_unique<kitt::harness::Child>();
    console_->start("kitt-console",
                    {std::string(KITT_BIN_DIR) + "/kitt-console", "--lcm-url",
                     kitt::harness::kLoopbackUrl, "--port", std::to_string(kPort)},
                    "/tmp/kitt_console_bench.log");
    const auto ready_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (apiState().is_null()) {
      if (std::chrono::steady_clock::now() > ready_deadline || !console_->running()) {
        why = "kitt-console did not answer: " + console_->output();
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    for (int k = 0; k < 2; ++k) {
      char error[256] = {0};
      ws_[k] = mg_connect_websocket_client("127.0.0.1", kPort, 0, error, sizeof(error), "/ws",
                                           nullptr, onWsData, onWsClose, &clients_[k]);
      if (ws_[k] == nullptr) {
        why = error;
        return false;
      }
    }
    return true;
  }
  void stop() {
    for (mg_connection*& c : ws_) {
      if (c != nullptr) mg_close_connection(c);
      c = nullptr;
    }
    if (console_) console_->stop();
    console_.reset();
  }
  pid_t pid() const { return console_ ? console_->pid() : -1; }
  int64_t wsMessages() const { return clients_[0].messages.load() + clients_[1].messages.load(); }

 private:
  std::unique_ptr<kitt::harness::Child> console_;
  Client clients_[2];
  mg_connection* ws_[2] = {nullptr, nullptr};
};

void BM_ConsoleStreaming(benchmark::State& state) {
  if (!privateBus(state)) return;
  using Clock = std::chrono::steady_clock;
  StreamingConsole console;
  std::string why;
  if (!console.start(why)) {
    state.SkipWithError(why.c_str());
    return;
  }

  lcm::LCM lcm(kitt::harness::kLoopbackUrl);
  kitt::lwr_status_t status{};
  status.num_joints = kJoints;
  for (auto* v : {&status.joint_position_measured, &status.joint_velocity_estimated,
                  &status.joint_position_commanded, &status.joint_position_ipo,
                  &status.joint_torque_measured, &status.joint_torque_commanded,
                  &status.joint_torque_external}) {
    v->assign(kJoints, 0.0);
  }
  kitt::lwr_command_t command{};
  command.num_joints = kJoints;
  command.joint_position.assign(kJoints, 0.0);
  command.num_torques = 0;
  kitt::ttc_status_t ttc{};
  ttc.num_stacks = 3;
  ttc.stack_names = {"[Tee]", "[Tic,Tee]", "[Tic]"};
  ttc.weights = {1.0, 0.0, 0.0};

  // Publishes the three channels at 1 kHz (paced on the steady clock) for @p seconds.
  int64_t utime = 0;
  int64_t published = 0;
  auto publishFor = [&](double seconds) {
    const auto start = Clock::now();
    auto next = start;
    const auto end = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
    while (Clock::now() < end) {
      utime += 1000;
      const double t = static_cast<double>(utime) * 1e-6;
      status.utime = command.utime = ttc.utime = utime;
      status.joint_position_measured[0] = 0.3 * std::sin(t);
      command.joint_position[0] = 0.3 * std::sin(t + 0.01);
      lcm.publish("LWR_STATUS", &status);
      lcm.publish("LWR_COMMAND", &command);
      lcm.publish("TTC_STATUS", &ttc);
      published += 3;
      next += std::chrono::milliseconds(1);
      if (next < Clock::now()) next = Clock::now();  // behind: no burst
      std::this_thread::sleep_until(next);
    }
  };

  const double window = windowSeconds();
  double cpu_percent = 0.0, busiest_percent = 0.0, msg_rate = 0.0, ws_rate = 0.0, took_rate = 0.0;
  double lag_ms = 0.0;
  for (auto _ : state) {
    publishFor(kWarmup_s);
    const std::string stat = "/proc/" + std::to_string(console.pid()) + "/stat";
    const double cpu0 = cpuSeconds(stat);
    const std::vector<ThreadCpu> threads0 = threadSeconds(console.pid());
    const int64_t pub0 = published;
    const int64_t took0 = busStateMessages();
    const int64_t ws0 = console.wsMessages();
    const auto t0 = Clock::now();
    publishFor(window);
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    const double cpu1 = cpuSeconds(stat);
    const std::vector<ThreadCpu> threads1 = threadSeconds(console.pid());
    cpu_percent = 100.0 * (cpu1 - cpu0) / wall;
    // Per thread (by id): the three busiest, named, as the label.
    std::vector<std::pair<double, std::string>> shares;
    for (const ThreadCpu& a : threads1) {
      for (const ThreadCpu& b : threads0) {
        if (a.tid == b.tid) shares.push_back({100.0 * (a.seconds - b.seconds) / wall, a.name + "/" + a.tid});
      }
    }
    std::sort(shares.rbegin(), shares.rend());
    std::ostringstream label;
    for (size_t k = 0; k < shares.size() && k < 3; ++k) {
      label << (k ? ", " : "threads: ") << shares[k].second << " " << std::fixed
            << std::setprecision(1) << shares[k].first << " %";
    }
    if (!shares.empty()) busiest_percent = shares[0].first;
    state.SetLabel(label.str());
    msg_rate = static_cast<double>(published - pub0) / wall;
    took_rate = static_cast<double>(busStateMessages() - took0) / wall;
    ws_rate = static_cast<double>(console.wsMessages() - ws0) / wall / 2.0;
    // How far the console's state is behind the bus (robot time) just after the window.
    const nlohmann::json shown = apiState();
    lag_ms = shown.is_object() ? static_cast<double>(utime - shown.value("utime", int64_t{0})) * 1e-3
                               : 1e9;
    state.SetIterationTime(wall);
  }
  console.stop();
  // A console that did not follow the bus cost little and proves nothing: its state must be
  // recent (the state is taken once per frame, 16.7 ms, from messages at most a batch rest old)
  // and both clients must get frames.
  if (lag_ms > kLagBound_ms || ws_rate < 30.0) {
    state.SkipWithError(("the console did not follow the bus: its state " + std::to_string(lag_ms) +
                         " ms behind, " + std::to_string(ws_rate) + " messages/s per client").c_str());
  }
  state.counters["console_cpu_percent"] = cpu_percent;
  state.counters["busiest_thread_percent"] = busiest_percent;
  state.counters["limit_percent"] = 5.0;
  state.counters["bus_messages_per_s"] = msg_rate;
  // What LCM handed the console of them (the state channels' surplus is dropped in LCM's
  // receive thread: queue capacity 1).
  state.counters["console_took_per_s"] = took_rate;
  state.counters["state_lag_ms"] = lag_ms;
  state.counters["ws_messages_per_client_per_s"] = ws_rate;
  state.counters["clients"] = 2;
  state.counters["window_s"] = window;
}
BENCHMARK(BM_ConsoleStreaming)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

// Percentile @p p (0..1) of @p v (sorted in place); 0 when empty.
double percentile(std::vector<double>& v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())));
  return v[k];
}

// The step times (µs) of the controller's TTC_STATUS while collecting.
struct StepLog {
  bool collecting = false;
  std::vector<double> step_us;
  int64_t seen = 0;
  void onTtc(const lcm::ReceiveBuffer*, const std::string&, const kitt::ttc_status_t* t) {
    ++seen;
    if (collecting) step_us.push_back(static_cast<double>(t->step_time_ns) * 1e-3);
  }
};

void BM_ControllerStepWithConsole(benchmark::State& state) {
  if (!privateBus(state)) return;
  using Clock = std::chrono::steady_clock;
  const std::string url = kitt::harness::kLoopbackUrl;
  kitt::harness::Child sim;
  kitt::harness::Child controller;
  sim.start("kitt-sim",
            {std::string(KITT_BIN_DIR) + "/kitt-sim", "--lcm-url", url, "--rate", "1", "--config",
             std::string(KITT_SOURCE_DIR) + "/scenarios/robot_task.yaml"},
            "/tmp/kitt_console_bench_sim.log", {.lcm_url = url});
  controller.start("kitt-controller",
                   {std::string(KITT_BIN_DIR) + "/kitt-controller", "--lcm-url", url},
                   "/tmp/kitt_console_bench_controller.log", {.lcm_url = url});
  lcm::LCM lcm(url);
  StepLog log;
  lcm.subscribe("TTC_STATUS", &StepLog::onTtc, &log)->setQueueCapacity(10000);
  // Handles the bus until @p end (the wait of this loop is LCM's own).
  auto handleUntil = [&](Clock::time_point end) {
    while (Clock::now() < end) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count();
      lcm.handleTimeout(static_cast<int>(std::max<int64_t>(1, std::min<int64_t>(left, 50))));
    }
  };
  const auto ready = Clock::now() + std::chrono::seconds(30);
  while (log.seen < 1000 && Clock::now() < ready) lcm.handleTimeout(50);
  if (log.seen < 1000) {
    state.SkipWithError(("no TTC_STATUS from kitt-controller:\n" + controller.output()).c_str());
    return;
  }
  const double window = windowSeconds();
  // Alternating windows: off, on, off, on (a trend of the machine's load falls on both).
  std::vector<double> off_us, on_us;
  double controller_cpu[2] = {0.0, 0.0};  // % of one core: off, on
  double console_cpu = 0.0;
  double wall_on = 0.0, wall_off = 0.0;
  const std::string controller_stat = "/proc/" + std::to_string(controller.pid()) + "/stat";
  for (auto _ : state) {
    for (int k = 0; k < 4; ++k) {
      const bool on = k % 2 == 1;
      StreamingConsole console;
      std::string why;
      if (on && !console.start(why)) {
        state.SkipWithError(why.c_str());
        return;
      }
      handleUntil(Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                     std::chrono::duration<double>(kWarmup_s)));
      const std::string console_stat = "/proc/" + std::to_string(console.pid()) + "/stat";
      const double c0 = cpuSeconds(controller_stat);
      const double k0 = on ? cpuSeconds(console_stat) : 0.0;
      const auto t0 = Clock::now();
      log.step_us.clear();
      log.collecting = true;
      handleUntil(t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(window)));
      log.collecting = false;
      const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
      controller_cpu[on ? 1 : 0] += 100.0 * (cpuSeconds(controller_stat) - c0);
      if (on) console_cpu += 100.0 * (cpuSeconds(console_stat) - k0);
      (on ? wall_on : wall_off) += wall;
      std::vector<double>& into = on ? on_us : off_us;
      into.insert(into.end(), log.step_us.begin(), log.step_us.end());
    }
    state.SetIterationTime(wall_on + wall_off);
  }
  if (!controller.running() || !sim.running()) {
    state.SkipWithError(("a process ended: " + controller.describeExit() + ", " + sim.describeExit()).c_str());
    return;
  }
  // Steps seen per second (TTC_STATUS, one per step: below 1000 when the simulator, paced by
  // the wall clock, falls behind on a loaded machine or a datagram is lost).
  state.counters["steps_per_s_off"] = static_cast<double>(off_us.size()) / std::max(wall_off, 1e-9);
  state.counters["steps_per_s_on"] = static_cast<double>(on_us.size()) / std::max(wall_on, 1e-9);
  for (auto [name, v] : {std::pair<const char*, std::vector<double>*>{"off", &off_us}, {"on", &on_us}}) {
    const std::string n = name;
    state.counters["step_p50_us_" + n] = percentile(*v, 0.5);
    state.counters["step_p99_us_" + n] = percentile(*v, 0.99);
    state.counters["step_p999_us_" + n] = percentile(*v, 0.999);
    state.counters["step_max_us_" + n] = percentile(*v, 1.0);
  }
  state.counters["controller_cpu_percent_off"] = controller_cpu[0] / std::max(wall_off, 1e-9);
  state.counters["controller_cpu_percent_on"] = controller_cpu[1] / std::max(wall_on, 1e-9);
  state.counters["console_cpu_percent"] = console_cpu / std::max(wall_on, 1e-9);
  state.counters["window_s"] = window;
}
BENCHMARK(BM_ControllerStepWithConsole)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
