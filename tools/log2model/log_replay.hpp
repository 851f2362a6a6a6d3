#pragma once
/// @file
/// Replaying a session log into the learner: the log's DEMONSTRATION and TEACH_COMMAND events,
/// read with lcm::LogFile, are published in log order on a private memq:// bus to a
/// kitt::learner::LearnerNode (the handlers kitt-learner runs live) working on a store
/// directory; the PRIMITIVE messages it publishes are collected, next to the PRIMITIVE events
/// the log holds. One call is one kitt-learner process of a session: a store that already holds
/// models is loaded and its newest versions republished first, as at a learner start.
///
/// The learner is deterministic (learner/README.md), so replaying a session's logs in order
/// on a fresh store reproduces the logged PRIMITIVE messages bit for bit, except utime (the
/// learner's clock when it published). comparePrimitives() says where two messages differ.
///
/// Not real-time; blocking (waits for the learner's worker, with a deadline).

#include <cstdint>
#include <string>
#include <vector>

#include "kitt/learner/learner_node.hpp"
#include "kitt/primitive_t.hpp"

namespace kitt::tools {

struct LearnerReplayResult {
  /// PRIMITIVE events of the log, in log order.
  std::vector<kitt::primitive_t> logged;
  /// PRIMITIVE messages the learner published during the replay, in order.
  std::vector<kitt::primitive_t> replayed;
  /// DEMONSTRATION and TEACH_COMMAND events fed to the learner.
  int demonstrations = 0;
  int commands = 0;
  /// Messages the learner rejected or ignored (LearnerNode::rejectedMessages()).
  int rejected = 0;
  /// LEARNER_STATUS event texts, in order (e.g. "fit ee from 5 demonstrations -> v1").
  std::vector<std::string> events;
};

/// Replays @p log_path into a LearnerNode built with @p config (config.store: the store
/// directory, created if missing). Waits until the learner is idle after the last event.
/// @throws kitt::core::ConfigError if the log cannot be opened, the store is unusable, or the
///   learner is not idle @p timeout_s seconds (wall clock) after the last event.
LearnerReplayResult replayIntoLearner(const std::string& log_path,
                                      const learner::LearnerNodeConfig& config,
                                      double timeout_s = 300.0);

/// Doubles of a replayed model may differ from the logged ones in the last bits when the log was
/// recorded on another CPU: glibc selects its exp/log implementations at run time by CPU feature
/// (checked: 2e6 exp/log results hash differently with GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA
/// on an AMD EPYC), and EM amplifies a last-bit difference: the curated logs replayed on that
/// machine differ by up to 7e-15 (a transition probability). On one machine the learner is
/// bit-exact. The comparison allows this relative difference (scale max(1, |a|, |b|)).
inline constexpr double kReplayRelativeTolerance = 1e-9;

/// "" if @p a and @p b are equal in every field but utime (doubles bit for bit or within
/// kReplayRelativeTolerance), else the first field that differs, e.g.
/// "position[812][2]: -0.00905 vs -0.00904 (1.2e-08)".
std::string comparePrimitives(const kitt::primitive_t& a, const kitt::primitive_t& b);

}  // namespace kitt::tools
