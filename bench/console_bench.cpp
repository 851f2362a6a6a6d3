// kitt-console's cost (bench/README.md): the CPU share of the kitt-console process while it
// streams a 1 kHz bus (LWR_STATUS, LWR_COMMAND and TTC_STATUS, 1 kHz each, as kitt-sim and
// kitt-controller publish them) to two WebSocket clients, against the 5 % of one core.
// The console runs as a child process on udpm in a private network namespace (root); its CPU
// time is read from /proc (user + system, every thread) over the measured window; the publisher
// and the clients are this process's and not counted.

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

void BM_ConsoleStreaming(benchmark::State& state) {
  if (::geteuid() != 0) {
    state.SkipWithError("needs root: the console runs on udpm in a private network namespace");
    return;
  }
  static const bool netns = kitt::harness::enterPrivateNetwork();
  if (!netns) {
    state.SkipWithError("cannot enter a private network namespace");
    return;
  }
  mg_init_library(MG_FEATURES_WEBSOCKET);
  kitt::harness::Child console;
  console.start("kitt-console",
                {std::string(KITT_BIN_DIR) + "/kitt-console", "--lcm-url", kitt::harness::kLoopbackUrl,
                 "--port", std::to_string(kPort)},
                "/tmp/kitt_console_bench.log");
  using Clock = std::chrono::steady_clock;
  const auto ready_deadline = Clock::now() + std::chrono::seconds(20);
  while (apiState().is_null()) {
    if (Clock::now() > ready_deadline || !console.running()) {
      state.SkipWithError(("kitt-console did not answer: " + console.output()).c_str());
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  Client clients[2];
  mg_connection* ws[2] = {nullptr, nullptr};
  for (int k = 0; k < 2; ++k) {
    char error[256] = {0};
    ws[k] = mg_connect_websocket_client("127.0.0.1", kPort, 0, error, sizeof(error), "/ws",
                                        nullptr, onWsData, onWsClose, &clients[k]);
    if (ws[k] == nullptr) {
      state.SkipWithError(error);
      return;
    }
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
  for (auto _ : state) {
    publishFor(kWarmup_s);
    const std::string stat = "/proc/" + std::to_string(console.pid()) + "/stat";
    const double cpu0 = cpuSeconds(stat);
    const std::vector<ThreadCpu> threads0 = threadSeconds(console.pid());
    const int64_t pub0 = published;
    const int64_t took0 = busStateMessages();
    const int64_t ws0 = clients[0].messages.load() + clients[1].messages.load();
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
    ws_rate = static_cast<double>(clients[0].messages.load() + clients[1].messages.load() - ws0) /
              wall / 2.0;
    state.SetIterationTime(wall);
  }
  for (mg_connection* c : ws) mg_close_connection(c);
  console.stop();
  // A console that did not receive the bus cost nothing and proves nothing.
  if (took_rate < 0.9 * msg_rate) {
    state.SkipWithError(("the console took " + std::to_string(took_rate) + " of " +
                         std::to_string(msg_rate) + " messages/s: the bus did not reach it").c_str());
  }
  state.counters["console_cpu_percent"] = cpu_percent;
  state.counters["busiest_thread_percent"] = busiest_percent;
  state.counters["limit_percent"] = 5.0;
  state.counters["bus_messages_per_s"] = msg_rate;
  state.counters["console_took_per_s"] = took_rate;  // what the console received of them
  state.counters["ws_messages_per_client_per_s"] = ws_rate;
  state.counters["clients"] = 2;
  state.counters["window_s"] = window;
}
BENCHMARK(BM_ConsoleStreaming)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
