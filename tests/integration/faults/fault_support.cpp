#include "fault_support.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "kitt/core/channels.hpp"
#include "kitt/sim_push_t.hpp"

namespace kitt::faults {

namespace {

using Clock = std::chrono::steady_clock;

template <typename Msg>
bool decodeInto(const lcm::ReceiveBuffer* rbuf, Msg& out) {
  return out.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) >= 0;
}

}  // namespace

bool enterPrivateNetwork(std::string* error) {
  static std::string why;
  static const bool ok = [] {
    if (::unshare(CLONE_NEWNET) != 0) {
      why = std::string("unshare(CLONE_NEWNET): ") + std::strerror(errno) + " (needs root)";
      return false;
    }
    if (shell("ip link set lo up && ip link set lo multicast on && "
              "ip route add 224.0.0.0/4 dev lo") != 0) {
      why = "cannot set up lo with a multicast route";
      return false;
    }
    return true;
  }();
  if (!ok && error != nullptr) *error = why;
  return ok;
}

bool enterPrivateMounts(std::string* error) {
  static std::string why;
  static const bool ok = [] {
    if (::unshare(CLONE_NEWNS) != 0) {
      why = std::string("unshare(CLONE_NEWNS): ") + std::strerror(errno) + " (needs root)";
      return false;
    }
    if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
      why = std::string("mount --make-rprivate /: ") + std::strerror(errno);
      return false;
    }
    return true;
  }();
  if (!ok && error != nullptr) *error = why;
  return ok;
}

int shell(const std::string& command) {
  const int st = std::system(command.c_str());
  return (st != -1 && WIFEXITED(st)) ? WEXITSTATUS(st) : -1;
}

// --- Child ----------------------------------------------------------------------------------

Child::~Child() {
  if (pid_ > 0) kill9();
}

bool Child::start(const std::vector<std::string>& argv, const std::string& log_path,
                  const std::string& lcm_url, int netns_fd) {
  log_ = log_path;
  status_ = 0;
  // Everything the child needs is prepared before fork (only async-signal-safe calls after).
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const std::string url_entry = "LCM_DEFAULT_URL=" + lcm_url;
  std::vector<char*> env;
  for (char** e = environ; *e != nullptr; ++e) {
    if (std::strncmp(*e, "LCM_DEFAULT_URL=", 16) != 0) env.push_back(*e);
  }
  env.push_back(const_cast<char*>(url_entry.c_str()));
  env.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) return false;
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(126);
    const int out = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (out >= 0) {
      ::dup2(out, STDOUT_FILENO);
      ::dup2(out, STDERR_FILENO);
    }
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, STDIN_FILENO);
    if (netns_fd >= 0 && ::setns(netns_fd, CLONE_NEWNET) != 0) ::_exit(125);
    ::execve(args[0], args.data(), env.data());
    ::_exit(127);
  }
  pid_ = pid;
  return true;
}

bool Child::running() {
  if (pid_ <= 0) return false;
  int st = 0;
  const pid_t r = ::waitpid(pid_, &st, WNOHANG);
  if (r == pid_) {
    status_ = st;
    pid_ = -1;
    return false;
  }
  return true;
}

void Child::signal(int sig) {
  if (pid_ > 0) ::kill(pid_, sig);
}

void Child::kill9() {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, &status_, 0);
  pid_ = -1;
}

bool Child::waitExit(double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (running()) {
    if (Clock::now() > deadline) return false;
    ::usleep(2000);  // polling the child's exit against a deadline
  }
  return true;
}

bool Child::stop(double grace_s) {
  if (pid_ <= 0) return true;
  signal(SIGTERM);
  if (waitExit(grace_s)) return true;
  kill9();
  return false;
}

bool Child::exitedWith(int code) const {
  return pid_ <= 0 && WIFEXITED(status_) && WEXITSTATUS(status_) == code;
}

bool Child::killedBy(int sig) const {
  return pid_ <= 0 && WIFSIGNALED(status_) && WTERMSIG(status_) == sig;
}

std::string Child::output() const {
  std::ifstream in(log_);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// --- NetnsHolder ----------------------------------------------------------------------------

NetnsHolder::~NetnsHolder() {
  if (fd_ >= 0) ::close(fd_);
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
}

bool NetnsHolder::start(std::string* error) {
  int ready[2];
  if (::pipe(ready) != 0) return false;
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) return false;
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    ::close(ready[0]);
    char ok = (::getppid() == parent && ::unshare(CLONE_NEWNET) == 0) ? 1 : 0;
    [[maybe_unused]] const ssize_t n = ::write(ready[1], &ok, 1);
    ::close(ready[1]);
    if (ok == 0) ::_exit(1);
    while (true) ::pause();  // holds the namespace until killed
  }
  pid_ = pid;
  ::close(ready[1]);
  char ok = 0;
  const ssize_t n = ::read(ready[0], &ok, 1);
  ::close(ready[0]);
  if (n != 1 || ok != 1) {
    if (error != nullptr) *error = "the namespace holder could not unshare(CLONE_NEWNET)";
    return false;
  }
  fd_ = ::open(("/proc/" + std::to_string(pid_) + "/ns/net").c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0 && error != nullptr) *error = std::string("open ns/net: ") + std::strerror(errno);
  return fd_ >= 0;
}

int NetnsHolder::shell(const std::string& command) const {
  return faults::shell("nsenter --net=/proc/" + std::to_string(pid_) + "/ns/net sh -c '" +
                       command + "'");
}

// --- BusMonitor -----------------------------------------------------------------------------

BusMonitor::BusMonitor(lcm::LCM& lcm) {
  lcm.subscribe(channels::kLwrStatus, &BusMonitor::onStatus, this)->setQueueCapacity(10000);
  lcm.subscribe(channels::kLwrCommand, &BusMonitor::onCommand, this)->setQueueCapacity(10000);
  lcm.subscribe(channels::kTtcStatus, &BusMonitor::onTtc, this)->setQueueCapacity(10000);
  lcm.subscribe(channels::kLwrFriState, &BusMonitor::onFriState, this);
  lcm.subscribe(channels::kLearnerStatus, &BusMonitor::onLearner, this);
  lcm.subscribe(channels::kPrimitive, &BusMonitor::onPrimitive, this);
  lcm.subscribe(channels::kDemonstration, &BusMonitor::onDemonstration, this);
}

bool BusMonitor::ignored(const lcm::ReceiveBuffer* rbuf) const {
  return ignore && ignore(rbuf->data, rbuf->data_size);
}

int BusMonitor::primitiveVersion(const std::string& name) const {
  int v = 0;
  for (const auto& p : primitives) {
    if (p.name == name) v = std::max(v, static_cast<int>(p.version));
  }
  return v;
}

int BusMonitor::learnerVersion(const std::string& name) const {
  for (const auto& p : learner.primitives) {
    if (p.name == name) return p.version;
  }
  return 0;
}

int BusMonitor::learnerQueue(const std::string& name) const {
  for (const auto& p : learner.primitives) {
    if (p.name == name) return p.queue_length;
  }
  return 0;
}

bool BusMonitor::learnerSaid(const std::string& text) const {
  for (const auto& e : learner_events) {
    if (e.find(text) != std::string::npos) return true;
  }
  return false;
}

std::string BusMonitor::summary() const {
  std::string out = "bus: " + std::to_string(statuses) + " LWR_STATUS (last utime " +
                    std::to_string(status.utime) + "), " + std::to_string(commands) +
                    " LWR_COMMAND, " + std::to_string(ttcs) + " TTC_STATUS (mode " +
                    std::to_string(ttc.mode) + "), " + std::to_string(learner_statuses) +
                    " LEARNER_STATUS, " + std::to_string(primitives.size()) + " PRIMITIVE, " +
                    std::to_string(demonstrations.size()) + " DEMONSTRATION, " +
                    std::to_string(undecodable) + " undecodable\n";
  const size_t first = learner_events.size() > 10 ? learner_events.size() - 10 : 0;
  for (size_t i = first; i < learner_events.size(); ++i) out += "  learner: " + learner_events[i] + "\n";
  return out;
}

void BusMonitor::onStatus(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  if (!decodeInto(rbuf, status)) {
    ++undecodable;
    return;
  }
  ++statuses;
  if (on_status) on_status(status);
}

void BusMonitor::onCommand(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  if (!decodeInto(rbuf, command)) {
    ++undecodable;
    return;
  }
  ++commands;
  if (on_command) on_command(command);
}

void BusMonitor::onTtc(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  if (!decodeInto(rbuf, ttc)) {
    ++undecodable;
    return;
  }
  ++ttcs;
}

void BusMonitor::onFriState(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  if (!decodeInto(rbuf, fri_state)) {
    ++undecodable;
    return;
  }
  ++fri_states;
}

void BusMonitor::onLearner(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  if (!decodeInto(rbuf, learner)) {
    ++undecodable;
    return;
  }
  ++learner_statuses;
  if (!learner.event.empty()) learner_events.push_back(learner.event);
}

void BusMonitor::onPrimitive(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  kitt::primitive_t p;
  if (!decodeInto(rbuf, p)) {
    ++undecodable;
    return;
  }
  primitives.push_back(std::move(p));
}

void BusMonitor::onDemonstration(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  kitt::demonstration_t d;
  if (!decodeInto(rbuf, d)) {
    ++undecodable;
    return;
  }
  demonstrations.push_back(std::move(d));
}

// --- misc -----------------------------------------------------------------------------------

bool waitFor(lcm::LCM& lcm, const std::function<bool()>& done, double timeout_s,
             const std::function<bool()>& abort, const std::function<void()>& each) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (!done()) {
    if (Clock::now() > deadline) return false;
    if (abort && abort()) return done();
    if (each) each();
    lcm.handleTimeout(each ? 1 : 5);
  }
  return true;
}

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
  kitt::teach_command_t m;
  m.utime = 0;
  m.sequence = sequence;
  m.command = command;
  m.primitive = primitive;
  m.num_params = static_cast<int32_t>(params.size());
  for (const auto& [name, value] : params) {
    m.param_names.push_back(name);
    m.param_values.push_back(value);
  }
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
