#pragma once
/// @file
/// Helpers of the fault-injection and multi-host tests on top of kitt::harness (processes,
/// namespaces, the bus monitor): the whole teaching loop driven from the bus, synthetic
/// primitives and demonstrations, store inspection. Not real-time; test code only.

#include <lcm/lcm-cpp.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "kitt/demonstration_t.hpp"
#include "kitt/harness/bus_monitor.hpp"
#include "kitt/harness/child.hpp"
#include "kitt/harness/netns.hpp"
#include "kitt/learner_status_t.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt::faults {

// The harness's processes, namespaces and bus monitor, by their short names in these tests.
using harness::BusMonitor;
using harness::Child;
using harness::ChildOptions;
using harness::enterPrivateMounts;
using harness::enterPrivateNetwork;
using harness::kLoopbackUrl;
using harness::NetnsHolder;
using harness::shell;
using harness::waitFor;

/// The teaching loop on a running kitt-sim (lockstep), kitt-controller and kitt-learner with
/// an empty store, driven from the bus as an operator would: five BATCH demonstrations of "ee"
/// from the flange's position and FIT (v1 comes back on PRIMITIVE); EXECUTE v1 with a 25 N
/// push on the flange (SIM_PUSH, 1 s from 0.8 s of execution), after which the controller
/// publishes a REFINEMENT, the learner refines it (v2); EXECUTE again runs v2 to its end.
struct RoundTrip {
  kitt::primitive_t v1;
  kitt::primitive_t v2;
  kitt::demonstration_t refinement;  ///< the controller's
  int executed_version = 0;          ///< TTC_STATUS primitive_version of the last execution
  double push_displacement = 0.0;    ///< m, largest flange deviation from v1's reference
  double wall_s = 0.0;
  std::string failed;  ///< which step failed (empty: all done)
};
/// @p abort and @p each as in waitFor; @p step_timeout_s bounds every step.
RoundTrip runRoundTrip(lcm::LCM& lcm, BusMonitor& bus, const std::function<bool()>& abort,
                       const std::function<void()>& each = {}, double step_timeout_s = 60.0);

/// Publishes a TEACH_COMMAND.
void sendCommand(lcm::LCM& lcm, int32_t sequence, int8_t command, const std::string& primitive,
                 const std::vector<std::pair<std::string, double>>& params = {});

/// A primitive as kitt-learner would publish it, without HMM parameters: a quintic (rest to
/// rest) straight line from @p from to @p to (m, world) over @p duration s, sampled every
/// @p period s, with its velocities.
kitt::primitive_t linePrimitive(const std::string& name, int version, const double (&from)[3],
                                const double (&to)[3], double duration, double period);

/// A BATCH demonstration of "ee" as the controller records it (10 ms samples): @p samples
/// points of a smooth pick-and-place-like path from @p start (m, world), 0.15 m along y with a
/// 0.08 m lift; variant @p k is shifted by 2 mm per k along x.
kitt::demonstration_t batchDemonstration(const std::string& id, int k, int samples,
                                         const double (&start)[3]);

/// A REFINEMENT of @p p: its reference trajectory with y shifted by @p dy, blended in with a
/// smoothstep over 2 s from @p correction_start (s).
kitt::demonstration_t refinementOf(const kitt::primitive_t& p, const std::string& id, double dy,
                                   double correction_start);

/// Files in @p dir whose name ends with @p suffix (0 when the folder does not exist).
int countFiles(const std::filesystem::path& dir, const std::string& suffix);
/// Temporary files of an atomic write (".tmp-" in the name) anywhere below @p root.
int countTemporaries(const std::filesystem::path& root);

/// Path of a fresh, empty temporary directory for this test (removed first if it exists).
std::string freshTempDir(const std::string& name);

}  // namespace kitt::faults
