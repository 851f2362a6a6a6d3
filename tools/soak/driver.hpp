#pragma once
/// @file
/// The real-time loop soak: kitt-sim paced at 1 kHz by the wall clock (--rate 1, not lockstep),
/// kitt-controller, kitt-learner and kitt-logger as separate processes over UDP multicast, plus
/// the passive probe (probe.hpp), while this driver keeps every process busy:
///
/// - teaches the "ee" primitive once (five seeded BATCH demonstrations of a 4 s pick-and-place
///   from the task's grasp position, FIT), before the window;
/// - executes it over and over (EXECUTE, HOME, EXECUTE, ...) with a simulated push on the flange
///   during each run (SIM_PUSH, 8 N for 1 s from 1 s into the run: the interaction task enters,
///   TTC blends, and the controller publishes its REFINEMENT of "ee" after the run);
/// - every refine_period seconds publishes a REFINEMENT of "ee": the newest reference with a
///   +-10 mm lateral correction from 40 % of its duration on (alternating sign, so repeated
///   refinements stay bounded). Each refinement makes the learner publish a new PRIMITIVE
///   (~50 kB on the bus), which the controller decodes between steps.
///
/// Resident memory (VmRSS) and CPU time of every process are sampled once per second over the
/// window. The result is one JSON document (see SoakResult in the README of bench/).

#include <nlohmann/json.hpp>

#include <string>

namespace kitt::soak {

struct SoakOptions {
  double duration_s = 10.0;     ///< measurement window, s (wall clock)
  double refine_period_s = 3.0; ///< injected refinement demonstrations, s
  bool execute = true;          ///< run the EXECUTE/HOME cycle with pushes
  /// > 0: kitt-sim and kitt-controller run under SCHED_FIFO at this priority (chrt -f), as the
  /// loop would on the robot PC; 0: the default scheduler (CFS), like every other process.
  int rt_priority = 0;
  std::string lcm_url;          ///< udpm:// bus
  std::string bin_dir;          ///< kitt-sim, kitt-controller, kitt-learner
  std::string data_dir;         ///< where scenarios/ is (kitt/core/data_dir.hpp)
  std::string run_dir;          ///< logs, store, probe output
  std::string out_path;         ///< JSON result
  std::string self_exe;         ///< this executable (runs the probe)
  std::string name = "soak";    ///< suite name in the JSON
};

/// Runs the soak and returns its result (also written to out_path). @throws std::runtime_error
/// when a process cannot be started, dies, or the set-up does not complete in time.
nlohmann::json runSoak(const SoakOptions& options);

/// One-paragraph summary of a result (what `./kitt bench` prints).
std::string summary(const nlohmann::json& result);

}  // namespace kitt::soak
