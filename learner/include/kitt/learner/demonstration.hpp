#pragma once
/// @file
/// A demonstration (a recorded trajectory), its validation, and the demonstration CSV format
/// of kitt-learn: a header row whose first column is `t` (s), then one column per dimension
/// (the names are kept), one row per sample, comma separated; blank lines are ignored.
///
/// RT-safe: no.

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "kitt/learner/hmm.hpp"

namespace kitt::learner {

enum class DemonstrationKind : int8_t { kBatch = 0, kRefinement = 1 };

/// A recorded trajectory of the end effector ("ee") or of a point on a link (null-space
/// primitive), robot base frame.
struct Demonstration {
  std::string id;
  /// "ee" or a URDF link name.
  std::string primitive = "ee";
  DemonstrationKind kind = DemonstrationKind::kBatch;
  /// REFINEMENT: the primitive version that was executed.
  int base_version = 0;
  std::string source;
  /// Recorded point in the link frame, m.
  std::array<double, 3> point_in_link{0.0, 0.0, 0.0};
  /// REFINEMENT: time from the execution start when the correction began, s (-1: unknown).
  double correction_start = -1.0;
  /// Nominal sample period, s.
  double sample_period = 0.01;
  /// Dimension names, e.g. x, y, z.
  std::vector<std::string> dim_names;
  /// Sample times, s (strictly increasing).
  Vector t;
  /// Positions, D x T (units of the data, m for kitt's primitives).
  Matrix position;
};

/// Checks a demonstration for learning with @p num_states states; returns "" if it is valid,
/// otherwise the first problem ("12 samples, fewer than the 7 states", "sample 5: x is nan",
/// "time not strictly increasing at sample 9 (0.08 after 0.09)", ...).
std::string validateDemonstration(const Demonstration& demo, int num_states);

/// The demonstration as a training sequence (times shifted to start at 0).
Sequence toSequence(const Demonstration& demo, double weight = 1.0);

/// Reads a demonstration CSV. The id is the file name, the sample period the median time step.
/// @throws kitt::core::ConfigError "<file>:<line>: <problem>" for a missing or unreadable
///   file, an empty file, a header without `t` first or without dimensions, a row with a
///   different number of cells than the header, a non-numeric or non-finite cell, or a time
///   that does not increase.
Demonstration readDemonstrationCsv(const std::filesystem::path& path);

/// Reads several CSVs and checks that they have the same dimension names and at least
/// @p num_states samples each.
/// @throws kitt::core::ConfigError naming the file and the problem.
std::vector<Demonstration> readDemonstrationCsvs(const std::vector<std::filesystem::path>& paths,
                                                 int num_states);

/// CSV text of a trajectory: header `t,<names...>` (and `d<name>` columns if velocity is given),
/// 17 significant digits.
std::string formatTrajectoryCsv(const Vector& t, const Matrix& position,
                                const std::vector<std::string>& names,
                                const Matrix* velocity = nullptr);

/// Writes @p contents to @p path atomically: a temporary file in the same folder, fsync, rename,
/// fsync of the folder. A reader sees the old file or the whole new one, never a part.
/// @p before_rename, if set, runs after the fsync of the temporary file and before the rename
/// (a fault-injection point for the crash tests).
/// @throws kitt::core::ConfigError if a step fails (the temporary file is removed).
void writeFileAtomically(const std::filesystem::path& path, const std::string& contents,
                         const std::function<void()>& before_rename = {});

/// Reads a whole file. @throws kitt::core::ConfigError if it cannot be read.
std::string readFile(const std::filesystem::path& path);

}  // namespace kitt::learner
