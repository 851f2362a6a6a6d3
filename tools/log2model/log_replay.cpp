#include "log_replay.hpp"

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "kitt/core/channels.hpp"
#include "kitt/core/check.hpp"
#include "kitt/learner_status_t.hpp"

namespace kitt::tools {
namespace {

using core::ConfigError;

struct Collector {
  std::vector<kitt::primitive_t>* primitives;
  std::vector<std::string>* events;
  void onPrimitive(const lcm::ReceiveBuffer*, const std::string&, const kitt::primitive_t* m) {
    primitives->push_back(*m);
  }
  void onStatus(const lcm::ReceiveBuffer*, const std::string&, const kitt::learner_status_t* m) {
    if (!m->event.empty()) events->push_back(m->event);
  }
};

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// Field-by-field comparison; each returns "" when equal. Doubles: bit for bit, or within
// kReplayRelativeTolerance (log_replay.hpp: glibc picks exp/log by CPU).
std::string same(const std::string& field, double a, double b) {
  if (std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b)) return "";
  const double scale = std::max({1.0, std::abs(a), std::abs(b)});
  if (std::abs(a - b) <= kReplayRelativeTolerance * scale) return "";
  return field + ": " + number(a) + " vs " + number(b) + " (" + number(std::abs(a - b)) + ")";
}

std::string sameInt(const std::string& field, int64_t a, int64_t b) {
  return a == b ? "" : field + ": " + std::to_string(a) + " vs " + std::to_string(b);
}

std::string same(const std::string& field, const std::string& a, const std::string& b) {
  return a == b ? "" : field + ": '" + a + "' vs '" + b + "'";
}

std::string same(const std::string& field, const double* a, const double* b, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    std::string d = same(field + "[" + std::to_string(i) + "]", a[i], b[i]);
    if (!d.empty()) return d;
  }
  return "";
}

std::string same(const std::string& field, const std::vector<double>& a,
                 const std::vector<double>& b) {
  if (a.size() != b.size()) {
    return field + ": " + std::to_string(a.size()) + " vs " + std::to_string(b.size()) +
           " values";
  }
  return same(field, a.data(), b.data(), a.size());
}

std::string same(const std::string& field, const std::vector<std::vector<double>>& a,
                 const std::vector<std::vector<double>>& b) {
  if (a.size() != b.size()) {
    return field + ": " + std::to_string(a.size()) + " vs " + std::to_string(b.size()) + " rows";
  }
  for (size_t i = 0; i < a.size(); ++i) {
    std::string d = same(field + "[" + std::to_string(i) + "]", a[i], b[i]);
    if (!d.empty()) return d;
  }
  return "";
}

}  // namespace

std::string comparePrimitives(const kitt::primitive_t& a, const kitt::primitive_t& b) {
  const std::string diffs[] = {
      same("name", a.name, b.name),
      sameInt("version", a.version, b.version),
      same("point_in_link", a.point_in_link, b.point_in_link, 3),
      sameInt("num_states", a.num_states, b.num_states),
      sameInt("num_mixtures", a.num_mixtures, b.num_mixtures),
      sameInt("dim", a.dim, b.dim),
      sameInt("num_transitions", a.num_transitions, b.num_transitions),
      same("priors", a.priors, b.priors),
      same("transitions", a.transitions, b.transitions),
      sameInt("num_gaussians", a.num_gaussians, b.num_gaussians),
      sameInt("cov_size", a.cov_size, b.cov_size),
      same("mixture_weights", a.mixture_weights, b.mixture_weights),
      same("means", a.means, b.means),
      same("covariances", a.covariances, b.covariances),
      same("time_mean", a.time_mean, b.time_mean),
      same("time_variance", a.time_variance, b.time_variance),
      same("time_space_covariance", a.time_space_covariance, b.time_space_covariance),
      same("state_durations", a.state_durations, b.state_durations),
      same("phase_mean", a.phase_mean, b.phase_mean),
      same("phase_variance", a.phase_variance, b.phase_variance),
      same("phase_space_covariance", a.phase_space_covariance, b.phase_space_covariance),
      same("phase_space_mean", a.phase_space_mean, b.phase_space_mean),
      same("state_weights", a.state_weights, b.state_weights),
      same("duration", a.duration, b.duration),
      same("log_likelihood", a.log_likelihood, b.log_likelihood),
      same("generation_method", a.generation_method, b.generation_method),
      same("sample_period", a.sample_period, b.sample_period),
      sameInt("num_samples", a.num_samples, b.num_samples),
      same("position", a.position, b.position),
      same("velocity", a.velocity, b.velocity),
  };
  for (const std::string& d : diffs) {
    if (!d.empty()) return d;
  }
  return "";
}

LearnerReplayResult replayIntoLearner(const std::string& log_path,
                                      const learner::LearnerNodeConfig& config,
                                      double timeout_s) {
  lcm::LogFile log(log_path, "r");
  if (!log.good()) throw ConfigError(log_path + ": cannot open the LCM log");
  lcm::LCM lcm("memq://");
  if (!lcm.good()) throw ConfigError("LCM: cannot open memq://");
  LearnerReplayResult result;
  Collector collector{&result.replayed, &result.events};
  lcm.subscribe(channels::kPrimitive, &Collector::onPrimitive, &collector);
  lcm.subscribe(channels::kLearnerStatus, &Collector::onStatus, &collector);
  learner::LearnerNode node(lcm, config);

  auto dispatch = [&] {
    while (lcm.handleTimeout(0) > 0) {
    }
  };
  int64_t utime = 0;
  for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
    const bool demo = e->channel == channels::kDemonstration;
    const bool command = e->channel == channels::kTeachCommand;
    if (e->channel == channels::kPrimitive) {
      kitt::primitive_t m;
      if (m.decode(e->data, 0, e->datalen) >= 0) result.logged.push_back(std::move(m));
      continue;
    }
    if (!demo && !command) continue;
    utime = e->timestamp;
    lcm.publish(e->channel, e->data, static_cast<unsigned>(e->datalen));
    dispatch();
    node.poll(utime);
    dispatch();
    result.demonstrations += demo ? 1 : 0;
    result.commands += command ? 1 : 0;
  }
  // Wait for the worker: handle what it publishes, poll with the log's clock moving on.
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!node.idle()) {
    if (std::chrono::steady_clock::now() > deadline) {
      throw ConfigError(log_path + ": the learner was still busy " + number(timeout_s) +
                        " s after the last event");
    }
    lcm.handleTimeout(5);
    utime += 5000;
    node.poll(utime);
  }
  dispatch();
  result.rejected = node.rejectedMessages();
  return result;
}

}  // namespace kitt::tools
