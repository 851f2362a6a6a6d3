// libFuzzer target for the simulator's scenario reader (sim::parseScenario over YAML, what
// kitt-sim --scenario and the session driver load), against the LWR 4+ model.
//
// Invariants: the reader throws only core::ConfigError (YAML errors included); an accepted
// scenario has finite obstacles with positive radii and unique names, interactions on moving
// links with resolved bodies, in-range obstacle and `after` references, a non-empty increasing
// path for pulls, finite positive parameters; validateScenario accepts it again; and the human
// model, run for one simulated second on a moving contact point, pushes with finite forces no
// larger than force.max.

#include <cmath>
#include <set>

#include "fuzz_util.hpp"
#include "kitt/core/check.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/sim/scenario.hpp"

namespace {

using kitt::fuzz::check;
using kitt::sim::Interaction;
using kitt::sim::Scenario;

bool finite(const kitt::core::Vector3& v) { return v.allFinite(); }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const kitt::core::KinematicModel model = kitt::core::KinematicModel::fromUrdfFile(
      kitt::fuzz::sourcePath("robots/lwr4plus.urdf"), "link_0", "link_7");
  Scenario s;
  try {
    s = kitt::sim::parseScenario(std::string(reinterpret_cast<const char*>(data), size), model,
                                 "fuzz");
  } catch (const kitt::core::ConfigError&) {
    return 0;
  } catch (const std::exception& e) {
    kitt::fuzz::unexpected("parseScenario", e.what());
  }
  const int n_obs = static_cast<int>(s.obstacles.size());
  std::set<std::string> names;
  for (const auto& o : s.obstacles) {
    check(std::isfinite(o.radius) && o.radius > 0.0, "obstacle radius");
    check(finite(o.p0) && finite(o.p1), "obstacle position");
    check(names.insert(o.name).second, "obstacle names not unique");
  }
  for (size_t i = 0; i < s.interactions.size(); ++i) {
    const Interaction& it = s.interactions[i];
    check(it.body >= 1 && it.body <= model.numJoints(), "interaction body");
    check(finite(it.p_LP) && finite(it.p_BP), "contact point");
    check(it.after < static_cast<int>(i), "after must name an earlier interaction");
    if (it.start == Interaction::Start::kNear) {
      check(it.start_obstacle >= 0 && it.start_obstacle < n_obs, "near obstacle index");
      check(std::isfinite(it.start_distance), "near distance");
    }
    if (it.start == Interaction::Start::kTime) {
      check(std::isfinite(it.start_time) && it.start_time >= 0.0, "start time");
    }
    if (it.start == Interaction::Start::kMoving) {
      check(std::isfinite(it.moving_for) && it.moving_for >= 0.0 && it.moving_speed > 0.0 &&
                std::isfinite(it.moving_speed),
            "moving_for");
      check(!it.moving_from || (finite(it.moving_at) && it.moving_within > 0.0), "moving from");
    }
    if (it.intent == Interaction::Intent::kPull) {
      check(!it.path.empty(), "pull without a path");
      for (size_t k = 0; k < it.path.size(); ++k) {
        check(std::isfinite(it.path[k].t) && it.path[k].t >= 0.0 && finite(it.path[k].p_W),
              "path point");
        check(k == 0 || it.path[k].t > it.path[k - 1].t, "path times do not increase");
      }
    } else {
      check(it.away_obstacle >= 0 && it.away_obstacle < n_obs, "push_away obstacle index");
      check(std::isfinite(it.clearance) && it.clearance > 0.0, "clearance");
    }
    for (const double v : {it.stiffness, it.force_initial, it.force_max, it.progress_window,
                           it.tolerance, it.duration}) {
      check(std::isfinite(v) && v > 0.0, "a positive parameter is not");
    }
    for (const double v : {it.damping, it.force_rate, it.progress_min}) {
      check(std::isfinite(v) && v >= 0.0, "a non-negative parameter is not");
    }
    check(it.force_max >= it.force_initial, "force max < initial");
  }
  try {
    kitt::sim::validateScenario(s, model);
  } catch (const std::exception& e) {
    kitt::fuzz::unexpected("validateScenario of an accepted scenario", e.what());
  }

  // One simulated second of the human on a contact point that drifts through the workspace.
  kitt::sim::HumanModel human;
  human.reset(s);
  const double dt = 0.01;
  for (int step = 0; step < 100; ++step) {
    const double t = step * dt;
    kitt::sim::armInteractions(s, human, t);
    const kitt::core::Vector3 v_W(0.1, -0.05, 0.02);
    const kitt::core::Vector3 p_W = kitt::core::Vector3(-0.5, 0.1, 0.4) + t * v_W;
    for (size_t k = 0; k < s.interactions.size(); ++k) {
      kitt::core::Vector3 target;
      const kitt::core::Vector3 f = kitt::sim::humanStep(s, static_cast<int>(k), human.states[k],
                                                          t, dt, p_W, v_W, target);
      check(f.allFinite(), "the simulated human's force is not finite");
      check(f.norm() <= s.interactions[k].force_max * (1.0 + 1e-12),
            "the simulated human pushes harder than force.max");
    }
  }
  return 0;
}
