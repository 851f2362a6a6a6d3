#pragma once
/// @file
/// The learner's store directory. Everything is ordered by one sequence number, given to each
/// demonstration and each FIT/RESET request when it arrives:
///
///   demos/<seq>-<id>.json          every accepted demonstration, written before it is used
///   jobs/<seq>-fit-<primitive>.json, jobs/<seq>-reset-<primitive>.json
///                                  requests not yet carried out (removed when done)
///   models/<primitive>/v<version>.json
///                                  every model version; each records the highest sequence
///                                  number it has learned (last_sequence)
///   rejected/<seq>-<id>.json (+ .bin for undecodable messages)
///                                  demonstrations that failed validation, with the reason
///   reset/<seq>-<primitive>/       what RESET put aside (models and demonstrations)
///   params.json                    eta, states, mixtures, splice, raw set by SET_PARAMS
///
/// Every file is written atomically (temporary file, fsync, rename, fsync of the folder). On
/// start, the work still to do is: every job file, and every REFINEMENT demonstration whose
/// sequence number is above its primitive's newest model's last_sequence.
///
/// Thread-safety: one thread writes demonstrations, jobs and params (the LCM thread); the
/// worker reads demonstrations and writes models; the two never touch the same file.
/// RT-safe: no.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "kitt/learner/demonstration.hpp"
#include "kitt/learner/model_file.hpp"

namespace kitt::learner {

/// Learning parameters settable by SET_PARAMS.
struct LearnerParams {
  double eta = 0.5;
  int states = 7;
  int mixtures = 1;
  /// Refined versions keep the previous reference before the correction's start (the reference
  /// splice, RefinementConfig::splice_reference). false: the reference is the refined model's
  /// own generation (the paper's mechanism without kitt's safeguard), to measure what the
  /// splice adds.
  bool splice = true;
  /// Raw refinement (RefinementConfig::raw): no splice, no end anchor, the refined model's own
  /// generation is the reference; splice is then ignored. Off by default.
  bool raw = false;
};

/// A request for the worker.
struct Job {
  enum class Kind { kFit, kReset, kLearn, kPublish };
  Kind kind = Kind::kLearn;
  uint64_t sequence = 0;
  std::string primitive;
  /// kLearn: the stored demonstration file.
  std::filesystem::path demo_path;
  LearnerParams params;
  /// Robot-clock time of the request, µs: the DEMONSTRATION's utime (kLearn) or the FIT/RESET
  /// command's (kFit, kReset); it becomes the new version's utime. Not stored with the job: work
  /// redone after a restart has 0 (unknown).
  int64_t utime = 0;
};

/// Fault-injection points (crash tests): called with "after-demo-stored",
/// "before-model-rename", "after-model-written".
using FaultHook = std::function<void(const std::string& point)>;

class Store {
 public:
  /// Opens (and creates) the store directory.
  /// @throws kitt::core::ConfigError if it cannot be created or written.
  explicit Store(std::filesystem::path root, FaultHook fault = {});

  const std::filesystem::path& root() const { return root_; }
  /// The highest sequence number found in the store at start (0 if empty).
  uint64_t maxSequence() const { return max_sequence_; }

  std::filesystem::path saveDemonstration(const Demonstration& demo, uint64_t sequence);
  void saveRejected(const Demonstration& demo, uint64_t sequence, const std::string& reason);
  void saveRejectedBytes(const void* data, size_t size, uint64_t sequence,
                         const std::string& reason);
  /// Moves a stored demonstration to rejected/ with a reason.
  void rejectStored(const std::filesystem::path& demo_path, const std::string& reason);

  /// Every stored demonstration in sequence order; unreadable ones are moved to rejected/ and
  /// reported in @p problems.
  struct StoredDemo {
    uint64_t sequence = 0;
    std::filesystem::path path;
    Demonstration demo;
  };
  std::vector<StoredDemo> demonstrations(std::vector<std::string>* problems = nullptr);

  void saveJob(const Job& job);
  void removeJob(const Job& job);
  /// Job files in sequence order (unreadable ones are removed and reported).
  std::vector<Job> jobs(std::vector<std::string>* problems = nullptr);

  /// Writes models/<name>/v<version>.json atomically (fault points before the rename and
  /// after it).
  void saveModel(const PrimitiveModel& model);
  /// The newest model of @p primitive that reads back and passes its checksum; newer files
  /// that do not are renamed to *.corrupt and reported in @p problems.
  std::optional<PrimitiveModel> newestModel(const std::string& primitive,
                                            std::vector<std::string>* problems = nullptr);
  /// Primitive names that have a models/ folder.
  std::vector<std::string> modelPrimitives() const;

  /// Moves the primitive's models and its demonstrations with a sequence number below
  /// @p sequence to reset/<sequence>-<primitive>/.
  void resetPrimitive(const std::string& primitive, uint64_t sequence);

  void saveParams(const LearnerParams& params);
  LearnerParams loadParams() const;

  /// A file-name-safe form of an id or primitive name ([A-Za-z0-9._-], others -> '_').
  static std::string safeName(const std::string& s);

 private:
  void fault(const std::string& point) const {
    if (fault_) fault_(point);
  }
  std::filesystem::path root_;
  FaultHook fault_;
  uint64_t max_sequence_ = 0;
};

}  // namespace kitt::learner
