#pragma once
/// @file
/// A primitive version (the HMM plus its identity) and its JSON file format.
///
/// File layout: {"format": "kitt-learner-model", "format_version": 1, "checksum":
/// "fnv1a64:<16 hex>", "model": {...}}. The checksum is FNV-1a 64 over the compact dump of the
/// "model" object (nlohmann_json dumps object keys sorted, and doubles so that they read back
/// bit-identically), so a truncated or edited file is detected.
///
/// RT-safe: no.

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "kitt/learner/demonstration.hpp"
#include "kitt/learner/generation.hpp"
#include "kitt/learner/hmm.hpp"

namespace kitt::learner {

inline constexpr int kModelFormatVersion = 1;
inline constexpr const char* kModelFormat = "kitt-learner-model";

/// One version of a primitive.
struct PrimitiveModel {
  /// "ee" or a URDF link name (kitt-learn: --name, default "primitive").
  std::string name = "primitive";
  /// 1 after the first fit, +1 per refinement or re-fit.
  int version = 1;
  std::vector<std::string> dim_names;
  /// Point on the link, link frame, m.
  std::array<double, 3> point_in_link{0.0, 0.0, 0.0};
  HmmModel hmm;
  /// How this version was made: "fit" or "refine", and from which demonstration ids.
  std::string origin = "fit";
  std::vector<std::string> demonstrations;
  /// Refinement: forgetting factor used and the correction start, s.
  double eta = 0.0;
  double correction_start = -1.0;
  /// Store bookkeeping: highest store sequence number learned into this version (0: none).
  uint64_t last_sequence = 0;
  /// Robot-clock time of the request this version was made for, µs (the last LWR_STATUS of
  /// the refinement's demonstration, or the FIT command's utime); 0 when unknown (kitt-learn,
  /// work redone after a restart). It is PRIMITIVE's utime, so a republished version carries
  /// the same time as when it was first published.
  int64_t utime = 0;
  /// Preferred generation method.
  GenerationMethod method = kDefaultGenerationMethod;
  /// Refined versions: the reference trajectory (previous reference before the correction,
  /// blended into the new model's generation after it; see refinement.hpp). Fitted versions
  /// have none: their reference is generate(hmm).
  std::optional<Trajectory> reference;

  /// This version's reference trajectory for a request (referenceTrajectory()).
  Trajectory trajectory(const GenerationRequest& request) const;
};

/// 64-bit FNV-1a of a byte string.
uint64_t fnv1a64(const std::string& bytes);

/// The JSON text of a model file.
std::string formatModelJson(const PrimitiveModel& model);

/// Parses a model file's text; @p file names it in messages.
/// @throws kitt::core::ConfigError "<file>: <problem>" for invalid JSON, a wrong format or
///   version, a checksum mismatch, missing or mistyped fields, or a model failing checkModel().
PrimitiveModel parseModelJson(const std::string& text, const std::string& file);

/// Reads and parses a model file.
PrimitiveModel readModelFile(const std::filesystem::path& path);

/// Writes a model file atomically (writeFileAtomically).
void writeModelFile(const std::filesystem::path& path, const PrimitiveModel& model,
                    const std::function<void()>& before_rename = {});

/// JSON text of a demonstration (format "kitt-learner-demonstration", with checksum); non-finite
/// values are written as null (rejected demonstrations are kept for inspection).
std::string formatDemonstrationJson(const Demonstration& demo, uint64_t sequence,
                                    const std::string& reason = "");

/// Parses a demonstration file written by formatDemonstrationJson.
/// @throws kitt::core::ConfigError naming the file and the problem.
Demonstration parseDemonstrationJson(const std::string& text, const std::string& file,
                                     uint64_t* sequence = nullptr);

}  // namespace kitt::learner
