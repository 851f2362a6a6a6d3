#include "kitt/sim/scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "kitt/core/check.hpp"

namespace kitt::sim {

namespace {

using core::ConfigError;
using core::Vector3;

using core::idx;

// Largest magnitude of any number in a scenario file.
constexpr double kMaxMagnitude = 1e6;

// Reader over one YAML file that names the field path in every error.
struct Reader {
  std::string source;

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw ConfigError(source + ": " + field + ": " + what);
  }

  double number(const YAML::Node& n, const std::string& field) const {
    if (!n || !n.IsScalar()) fail(field, "expected a number");
    double v = 0.0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(field, "expected a number, got '" + n.Scalar() + "'");
    }
    if (!std::isfinite(v)) fail(field, "expected a finite number, got '" + n.Scalar() + "'");
    // Every scenario quantity (m, s, N, N/m, N s/m, N/s) is far smaller in SI; larger ones
    // overflow the hand's force (K (x - p) is not finite for K = 1e300).
    if (std::abs(v) > kMaxMagnitude) {
      fail(field, "expected a magnitude <= 1e6, got '" + n.Scalar() + "'");
    }
    return v;
  }

  double number(const YAML::Node& map, const char* key, const std::string& field,
                double fallback) const {
    const YAML::Node n = map[key];
    if (!n) return fallback;
    return number(n, field + "." + key);
  }

  double positive(const YAML::Node& map, const char* key, const std::string& field,
                  double fallback) const {
    const double v = number(map, key, field, fallback);
    if (!(v > 0.0)) fail(field + "." + key, "expected > 0, got " + std::to_string(v));
    return v;
  }

  double nonNegative(const YAML::Node& map, const char* key, const std::string& field,
                     double fallback) const {
    const double v = number(map, key, field, fallback);
    if (v < 0.0) fail(field + "." + key, "expected >= 0, got " + std::to_string(v));
    return v;
  }

  Vector3 vec3(const YAML::Node& n, const std::string& field) const {
    if (!n || !n.IsSequence() || n.size() != 3) fail(field, "expected [x, y, z] (m)");
    return {number(n[0], field + "[0]"), number(n[1], field + "[1]"), number(n[2], field + "[2]")};
  }

  std::string text(const YAML::Node& n, const std::string& field) const {
    if (!n || !n.IsScalar()) fail(field, "expected a name");
    return n.Scalar();
  }

  YAML::Node map(const YAML::Node& n, const std::string& field) const {
    if (!n || !n.IsMap()) fail(field, "expected a mapping");
    return n;
  }
};

int obstacleIndex(const Scenario& s, const std::string& name) {
  for (size_t i = 0; i < s.obstacles.size(); ++i) {
    if (s.obstacles[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

Vector3 closestOnSegment(const Vector3& a, const Vector3& b, const Vector3& p) {
  const Vector3 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0.0) return a;
  const double t = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return a + t * ab;
}

// How long the contact point must stay faster than moving_speed to count as moving, s.
constexpr double kMovingDebounce = 0.05;

// Relaxation time of the hand's integral push while the robot follows, s.
constexpr double kPushRelaxTime = 0.3;

Vector3 pathTarget(const std::vector<Waypoint>& path, double t_rel, const Vector3& start_W) {
  // A `p: start` point keeps its offset from the start in p_W.
  auto at = [&](size_t i) { return path[i].at_start ? Vector3(start_W + path[i].p_W) : path[i].p_W; };
  if (t_rel <= path.front().t) return at(0);
  for (size_t i = 1; i < path.size(); ++i) {
    if (t_rel <= path[i].t) {
      const double s = (t_rel - path[i - 1].t) / (path[i].t - path[i - 1].t);
      return at(i - 1) + s * (at(i) - at(i - 1));
    }
  }
  return at(path.size() - 1);
}

Obstacle parseObstacle(const Reader& rd, const YAML::Node& n, const std::string& field) {
  rd.map(n, field);
  Obstacle o;
  o.name = rd.text(n["name"], field + ".name");
  if (n["sphere"]) {
    const std::string f = field + ".sphere";
    const YAML::Node& s = rd.map(n["sphere"], f);
    o.kind = Obstacle::Kind::kSphere;
    o.p0 = rd.vec3(s["center"], f + ".center");
    o.p1 = o.p0;
    o.radius = rd.positive(s, "radius", f, 0.0);
  } else if (n["capsule"]) {
    const std::string f = field + ".capsule";
    const YAML::Node& c = rd.map(n["capsule"], f);
    o.kind = Obstacle::Kind::kCapsule;
    o.p0 = rd.vec3(c["p0"], f + ".p0");
    o.p1 = rd.vec3(c["p1"], f + ".p1");
    o.radius = rd.positive(c, "radius", f, 0.0);
  } else {
    rd.fail(field, "expected a 'sphere' or a 'capsule' entry");
  }
  return o;
}

Interaction parseInteraction(const Reader& rd, const YAML::Node& n, const std::string& field,
                             const Scenario& s) {
  rd.map(n, field);
  Interaction it;
  it.name = n["name"] ? rd.text(n["name"], field + ".name") : field;
  it.link = rd.text(n["link"], field + ".link");
  it.p_LP = n["point"] ? rd.vec3(n["point"], field + ".point") : Vector3::Zero();

  if (n["after"]) {
    const std::string name = rd.text(n["after"], field + ".after");
    for (size_t i = 0; i < s.interactions.size(); ++i) {
      if (s.interactions[i].name == name) it.after = static_cast<int>(i);
    }
    if (it.after < 0) {
      rd.fail(field + ".after", "no earlier interaction named '" + name + "'");
    }
  }
  if (n["cue"]) {
    it.cue = rd.text(n["cue"], field + ".cue");
    if (it.cue.empty()) rd.fail(field + ".cue", "expected a name, got an empty one");
  }
  const std::string fs = field + ".start";
  const YAML::Node& st = rd.map(n["start"], fs);
  if (st["time"]) {
    it.start = Interaction::Start::kTime;
    it.start_time = rd.nonNegative(st, "time", fs, 0.0);
  } else if (st["near"]) {
    const std::string f = fs + ".near";
    const YAML::Node& nr = rd.map(st["near"], f);
    it.start = Interaction::Start::kNear;
    const std::string name = rd.text(nr["obstacle"], f + ".obstacle");
    it.start_obstacle = obstacleIndex(s, name);
    if (it.start_obstacle < 0) rd.fail(f + ".obstacle", "no obstacle named '" + name + "'");
    it.start_distance = rd.number(nr["distance"], f + ".distance");
  } else if (st["moving_for"]) {
    it.start = Interaction::Start::kMoving;
    it.moving_for = rd.nonNegative(st, "moving_for", fs, 0.0);
    it.moving_speed = rd.positive(st, "speed", fs, it.moving_speed);
    // A whole number here; its range is checked with the rest in validateScenario.
    const double skip = rd.nonNegative(st, "skip", fs, 0.0);
    if (skip != std::floor(skip)) {
      rd.fail(fs + ".skip", "expected a whole number of motions, got " + std::to_string(skip));
    }
    it.moving_skip = static_cast<int>(skip);  // |skip| <= 1e6 (Reader::number)
    if (st["from"]) {
      const std::string f = fs + ".from";
      const YAML::Node& fr = rd.map(st["from"], f);
      it.moving_from = true;
      it.moving_at = rd.vec3(fr["point"], f + ".point");
      it.moving_within = rd.positive(fr, "within", f, 0.0);
    }
  } else {
    rd.fail(fs, "expected 'time', 'near' or 'moving_for'");
  }

  if (n["pull"]) {
    const std::string f = field + ".pull";
    const YAML::Node& p = rd.map(n["pull"], f);
    it.intent = Interaction::Intent::kPull;
    if (p["target"]) {
      it.path.push_back({0.0, rd.vec3(p["target"], f + ".target")});
    } else if (p["path"] && p["path"].IsSequence() && p["path"].size() > 0) {
      for (size_t i = 0; i < p["path"].size(); ++i) {
        const std::string fi = f + ".path[" + std::to_string(i) + "]";
        const YAML::Node& w = rd.map(p["path"][i], fi);
        Waypoint wp;
        wp.t = rd.number(w["t"], fi + ".t");
        if (w["p"] && w["p"].IsScalar() && w["p"].Scalar() == "start") {
          wp.at_start = true;
          if (w["offset"]) wp.p_W = rd.vec3(w["offset"], fi + ".offset");
        } else {
          if (w["offset"]) rd.fail(fi + ".offset", "an offset needs 'p: start'");
          wp.p_W = rd.vec3(w["p"], fi + ".p");
        }
        if (!it.path.empty() && !(wp.t > it.path.back().t)) {
          rd.fail(fi + ".t", "times must increase, got " + std::to_string(wp.t) + " after " +
                                 std::to_string(it.path.back().t));
        }
        if (wp.t < 0.0) rd.fail(fi + ".t", "expected >= 0, got " + std::to_string(wp.t));
        it.path.push_back(wp);
      }
    } else {
      rd.fail(f, "expected 'target: [x, y, z]' or a non-empty 'path'");
    }
  } else if (n["push_away"]) {
    const std::string f = field + ".push_away";
    const YAML::Node& p = rd.map(n["push_away"], f);
    it.intent = Interaction::Intent::kPushAway;
    const std::string name = rd.text(p["obstacle"], f + ".obstacle");
    it.away_obstacle = obstacleIndex(s, name);
    if (it.away_obstacle < 0) rd.fail(f + ".obstacle", "no obstacle named '" + name + "'");
    it.clearance = rd.positive(p, "clearance", f, it.clearance);
  } else {
    rd.fail(field, "expected an intention: 'pull' or 'push_away'");
  }

  it.stiffness = rd.positive(n, "stiffness", field, it.stiffness);
  it.damping = rd.nonNegative(n, "damping", field, it.damping);
  it.integral = rd.nonNegative(n, "integral", field, it.integral);
  if (n["force"]) {
    const std::string f = field + ".force";
    const YAML::Node& fo = rd.map(n["force"], f);
    it.force_initial = rd.positive(fo, "initial", f, it.force_initial);
    it.force_max = rd.positive(fo, "max", f, std::max(it.force_max, it.force_initial));
    it.force_rate = rd.nonNegative(fo, "rate", f, it.force_rate);
    if (it.force_max < it.force_initial) {
      rd.fail(f + ".max", "expected >= initial (" + std::to_string(it.force_initial) +
                              "), got " + std::to_string(it.force_max));
    }
  }
  if (n["progress"]) {
    const std::string f = field + ".progress";
    const YAML::Node& pr = rd.map(n["progress"], f);
    it.progress_window = rd.positive(pr, "window", f, it.progress_window);
    it.progress_min = rd.nonNegative(pr, "min", f, it.progress_min);
  }
  if (n["end"]) {
    const std::string f = field + ".end";
    const YAML::Node& e = rd.map(n["end"], f);
    it.tolerance = rd.positive(e, "tolerance", f, it.tolerance);
    it.duration = rd.positive(e, "duration", f, it.duration);
  }
  return it;
}

}  // namespace

SensingParams parseSensing(const Reader& rd, const YAML::Node& n) {
  if (n.IsScalar()) return sensingPreset(n.Scalar(), rd.source + ": sensing");
  rd.map(n, "sensing");
  const char* known[] = {"preset", "seed", "torque_bias", "torque_noise", "payload",
                         "inertia_error", "cycle_jitter", "hand"};
  bool custom = false;
  for (const auto& kv : n) {
    const std::string key = kv.first.Scalar();
    bool ok = false;
    for (const char* k : known) ok = ok || key == k;
    if (!ok) {
      rd.fail("sensing." + key, "unknown key (expected preset, seed, torque_bias, torque_noise, "
                                "payload, inertia_error, cycle_jitter or hand)");
    }
    custom = custom || key != "preset";
  }
  SensingParams s = n["preset"] ? sensingPreset(rd.text(n["preset"], "sensing.preset"),
                                                rd.source + ": sensing.preset")
                                : idealSensing();
  if (custom) s.preset = "custom";
  if (const YAML::Node seed = n["seed"]) {
    const double v = rd.number(seed, "sensing.seed");
    if (v < 0.0 || v != std::floor(v)) rd.fail("sensing.seed", "expected a whole number >= 0");
    s.seed = static_cast<uint64_t>(v);
  }
  s.torque_bias = rd.nonNegative(n, "torque_bias", "sensing", s.torque_bias);
  s.torque_noise = rd.nonNegative(n, "torque_noise", "sensing", s.torque_noise);
  s.inertia_error = rd.nonNegative(n, "inertia_error", "sensing", s.inertia_error);
  s.cycle_jitter = rd.nonNegative(n, "cycle_jitter", "sensing", s.cycle_jitter);
  if (const YAML::Node p = n["payload"]) {
    rd.map(p, "sensing.payload");
    for (const auto& kv : p) {
      const std::string key = kv.first.Scalar();
      if (key != "mass" && key != "com") {
        rd.fail("sensing.payload." + key, "unknown key (expected mass or com)");
      }
    }
    s.payload_mass = rd.nonNegative(p, "mass", "sensing.payload", s.payload_mass);
    if (p["com"]) s.payload_com = rd.vec3(p["com"], "sensing.payload.com");
  }
  if (const YAML::Node h = n["hand"]) {
    rd.map(h, "sensing.hand");
    for (const auto& kv : h) {
      const std::string key = kv.first.Scalar();
      if (key != "grip_along" && key != "tremor" && key != "tremor_hz" &&
          key != "reaction_delay") {
        rd.fail("sensing.hand." + key,
                "unknown key (expected grip_along, tremor, tremor_hz or reaction_delay)");
      }
    }
    s.hand.grip_along = rd.nonNegative(h, "grip_along", "sensing.hand", s.hand.grip_along);
    s.hand.tremor = rd.nonNegative(h, "tremor", "sensing.hand", s.hand.tremor);
    s.hand.tremor_hz = rd.positive(h, "tremor_hz", "sensing.hand", s.hand.tremor_hz);
    s.hand.reaction_delay =
        rd.nonNegative(h, "reaction_delay", "sensing.hand", s.hand.reaction_delay);
  }
  return s;
}

Scenario parseScenario(const std::string& yaml, const core::KinematicModel& model,
                       const std::string& source) {
  Reader rd{source};
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": not valid YAML: " + e.what());
  }
  Scenario s;
  s.source = source;
  if (root.IsNull()) return s;
  rd.map(root, "top level");
  for (const auto& kv : root) {
    const std::string key = kv.first.Scalar();
    if (key != "obstacles" && key != "interactions" && key != "sensing" && key != "part") {
      rd.fail(key, "unknown key (expected 'obstacles', 'interactions', 'part' or 'sensing')");
    }
  }
  try {
    if (const YAML::Node part = root["part"]) {
      rd.map(part, "part");
      for (const auto& kv : part) {
        const std::string key = kv.first.Scalar();
        if (key != "position" && key != "radius") {
          rd.fail("part." + key, "unknown key (expected position or radius)");
        }
      }
      s.part.present = true;
      s.part.position = rd.vec3(part["position"], "part.position");
      s.part.radius = rd.positive(part, "radius", "part", s.part.radius);
    }
    if (const YAML::Node sensing = root["sensing"]) s.sensing = parseSensing(rd, sensing);
    if (const YAML::Node obs = root["obstacles"]) {
      if (!obs.IsSequence()) rd.fail("obstacles", "expected a list");
      for (size_t i = 0; i < obs.size(); ++i) {
        s.obstacles.push_back(parseObstacle(rd, obs[i], "obstacles[" + std::to_string(i) + "]"));
      }
    }
    if (const YAML::Node its = root["interactions"]) {
      if (!its.IsSequence()) rd.fail("interactions", "expected a list");
      for (size_t i = 0; i < its.size(); ++i) {
        s.interactions.push_back(
            parseInteraction(rd, its[i], "interactions[" + std::to_string(i) + "]", s));
      }
    }
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": " + e.what());
  }
  validateScenario(s, model);
  return s;
}

Scenario loadScenario(const std::string& path, const core::KinematicModel& model) {
  std::ifstream in(path);
  if (!in) throw ConfigError("scenario file '" + path + "' cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  return parseScenario(ss.str(), model, path);
}

void validateScenario(Scenario& s, const core::KinematicModel& model) {
  for (size_t i = 0; i < s.obstacles.size(); ++i) {
    const Obstacle& o = s.obstacles[i];
    const std::string f = s.source + ": obstacles[" + std::to_string(i) + "]";
    if (!(o.radius > 0.0) || !std::isfinite(o.radius)) {
      throw ConfigError(f + ".radius: expected > 0, got " + std::to_string(o.radius));
    }
    if (obstacleIndex(s, o.name) != static_cast<int>(i)) {
      throw ConfigError(f + ".name: '" + o.name + "' is used twice");
    }
  }
  for (size_t i = 0; i < s.interactions.size(); ++i) {
    Interaction& it = s.interactions[i];
    const std::string f = s.source + ": interactions[" + std::to_string(i) + "]";
    const int link = model.findLink(it.link);
    if (link < 0) {
      throw ConfigError(f + ".link: '" + it.link + "' is not on the chain from '" +
                        model.baseLinkName() + "' to '" + model.tipLinkName() + "'");
    }
    const core::LinkFrame& lf = model.link(link);
    if (lf.body < 1) {
      throw ConfigError(f + ".link: '" + it.link + "' does not move (it is part of the base)");
    }
    it.body = lf.body;
    it.p_BP = lf.X_BL * it.p_LP;
    if (it.intent == Interaction::Intent::kPull && it.path.empty()) {
      throw ConfigError(f + ".pull: no target");
    }
    const int n_obs = static_cast<int>(s.obstacles.size());
    if (it.start == Interaction::Start::kNear &&
        (it.start_obstacle < 0 || it.start_obstacle >= n_obs)) {
      throw ConfigError(f + ".start.near.obstacle: index " + std::to_string(it.start_obstacle) +
                        " out of range");
    }
    if (it.intent == Interaction::Intent::kPushAway &&
        (it.away_obstacle < 0 || it.away_obstacle >= n_obs)) {
      throw ConfigError(f + ".push_away.obstacle: index " + std::to_string(it.away_obstacle) +
                        " out of range");
    }
    if (it.moving_skip < 0 || it.moving_skip > 1000) {
      throw ConfigError(f + ".start.skip: expected 0..1000, got " +
                        std::to_string(it.moving_skip));
    }
    if (!(it.force_max >= it.force_initial) || !(it.force_initial > 0.0)) {
      throw ConfigError(f + ".force: expected 0 < initial <= max, got initial " +
                        std::to_string(it.force_initial) + ", max " +
                        std::to_string(it.force_max));
    }
  }
}

double segmentSegmentDistance(const Vector3& p0, const Vector3& p1, const Vector3& q0,
                              const Vector3& q1) {
  // Closest points of two segments: minimise |p0 + s d1 - q0 - t d2| over s, t in [0, 1]
  // (unconstrained solution, then clamp one parameter and re-solve the other).
  const Vector3 d1 = p1 - p0;
  const Vector3 d2 = q1 - q0;
  const Vector3 r = p0 - q0;
  const double a = d1.squaredNorm();
  const double e = d2.squaredNorm();
  const double f = d2.dot(r);
  constexpr double kTiny = 1e-18;
  double s = 0.0;
  double t = 0.0;
  if (a <= kTiny && e <= kTiny) return r.norm();
  if (a <= kTiny) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kTiny) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double denom = a * e - b * b;
      s = denom > kTiny ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

double pointObstacleDistance(const Vector3& p_W, const Obstacle& o) {
  return (p_W - closestOnSegment(o.p0, o.p1, p_W)).norm() - o.radius;
}

double capsuleObstacleDistance(const Vector3& a, const Vector3& b, double r, const Obstacle& o) {
  return segmentSegmentDistance(a, b, o.p0, o.p1) - r - o.radius;
}

void HumanModel::reset(const Scenario& scenario) {
  states.assign(scenario.interactions.size(), InteractionState{});
}

void armInteractions(const Scenario& scenario, HumanModel& human, double t) {
  for (size_t k = 0; k < scenario.interactions.size(); ++k) {
    InteractionState& st = human.states[k];
    if (st.armed) continue;
    const Interaction& it = scenario.interactions[k];
    if (!it.cue.empty() && !st.cued) continue;
    const double t_cue = it.cue.empty() ? 0.0 : st.t_cued;
    const int after = it.after;
    if (after < 0) {
      st.armed = true;
      st.t_armed = t_cue;
    } else if (human.states[idx(after)].phase == InteractionPhase::kDone) {
      st.armed = true;
      st.t_armed = std::max(t, t_cue);
    }
  }
}

int cueInteractions(const Scenario& scenario, HumanModel& human, const std::string& name,
                    double t) {
  int n = 0;
  for (size_t k = 0; k < scenario.interactions.size(); ++k) {
    InteractionState& st = human.states[k];
    if (scenario.interactions[k].cue != name || st.cued) continue;
    st.cued = true;
    st.t_cued = t;
    ++n;
  }
  return n;
}

Vector3 humanStep(const Scenario& scenario, int k, InteractionState& st, double t, double dt,
                  const Vector3& p_W, const Vector3& v_W, Vector3& target_W) {
  return humanStep(scenario, k, st, t, dt, p_W, v_W, p_W, v_W, target_W);
}

Vector3 humanStep(const Scenario& scenario, int k, InteractionState& st, double t, double dt,
                  const Vector3& p_now_W, const Vector3& v_now_W, const Vector3& p_W,
                  const Vector3& v_W, Vector3& target_W) {
  // p_W, v_W: what the human perceives (its decisions); p_now_W, v_now_W: the grip's spring.
  const Interaction& it = scenario.interactions[idx(k)];
  target_W = p_W;
  if (st.phase == InteractionPhase::kDone) return Vector3::Zero();
  if (st.phase == InteractionPhase::kPending) {
    if (!st.armed) return Vector3::Zero();
    bool go = false;
    switch (it.start) {
      case Interaction::Start::kTime:
        go = t >= st.t_armed + it.start_time;
        break;
      case Interaction::Start::kNear:
        go = pointObstacleDistance(p_W, scenario.obstacles[idx(it.start_obstacle)]) <=
             it.start_distance;
        break;
      case Interaction::Start::kMoving:
        // A new motion: the point must first be seen at rest after arming (the robot finished
        // its previous execution), then start moving.
        if (!st.seen_rest) {
          st.seen_rest = v_W.norm() < it.moving_speed &&
                         (!it.moving_from || (p_W - it.moving_at).norm() <= it.moving_within);
        } else if (st.moving_since < 0.0) {
          // Moving means faster than the threshold for kMovingDebounce without a break: a
          // one-step velocity spike (the servo taking up a new command) is not a motion.
          if (v_W.norm() < it.moving_speed) {
            st.fast_since = -1.0;
          } else if (st.fast_since < 0.0) {
            st.fast_since = t;
          }
          if (st.fast_since >= 0.0 && t - st.fast_since >= kMovingDebounce) {
            st.moving_since = st.fast_since;
          }
        }
        go = st.moving_since >= 0.0 && t - st.moving_since >= it.moving_for;
        if (go && st.motions_skipped < it.moving_skip) {
          // A motion the human only watches: wait for the next rest and motion.
          ++st.motions_skipped;
          st.seen_rest = false;
          st.moving_since = -1.0;
          st.fast_since = -1.0;
          go = false;
        }
        break;
    }
    if (!go) return Vector3::Zero();
    st.phase = InteractionPhase::kActive;
    st.t_start = t;
    st.force_limit = it.force_initial;
    st.start_point_W = p_now_W;  // the hand takes the point where it is
    st.push_W.setZero();
    st.window_start = t;
    st.window_distance = -1.0;
    st.escalating = false;
  }

  const double t_rel = t - st.t_start;
  bool reached = false;
  if (it.intent == Interaction::Intent::kPull) {
    target_W = pathTarget(it.path, t_rel, st.start_point_W);
    reached = t_rel >= it.path.back().t &&
              (pathTarget(it.path, it.path.back().t, st.start_point_W) - p_W).norm() <= it.tolerance;
  } else {
    // Push away: pull toward the point at the wanted clearance from the obstacle's surface,
    // straight out from the closest point of its axis.
    const Obstacle& o = scenario.obstacles[idx(it.away_obstacle)];
    const Vector3 c = closestOnSegment(o.p0, o.p1, p_W);
    Vector3 dir = p_W - c;
    const double len = dir.norm();
    dir = len > 1e-9 ? Vector3(dir / len) : Vector3::UnitZ();
    target_W = c + dir * (o.radius + it.clearance);
    reached = len - o.radius >= it.clearance - it.tolerance;
  }
  if (reached || t_rel >= it.duration) {
    st.phase = InteractionPhase::kDone;
    st.reached = reached;
    st.t_end = t;
    return Vector3::Zero();
  }

  // Escalation: once per progress window, compare the distance to the target with the one at
  // the window's start; not following by progress_min means push harder during the next window.
  const double d = (target_W - p_W).norm();
  if (st.window_distance < 0.0) st.window_distance = d;
  if (t - st.window_start >= it.progress_window) {
    st.escalating = st.window_distance - d < it.progress_min;
    st.window_start = t;
    st.window_distance = d;
  }
  if (st.escalating) st.force_limit = std::min(it.force_max, st.force_limit + it.force_rate * dt);

  if (it.integral > 0.0) {
    // The push grows only while the robot does not follow; while it follows it relaxes (time
    // constant kPushRelaxTime), so it does not carry the arm past a target that stopped.
    if (st.escalating) {
      st.push_W += it.integral * dt * (target_W - p_W);
    } else {
      st.push_W *= std::exp(-dt / kPushRelaxTime);
    }
    const double pn = st.push_W.norm();
    if (pn > it.force_max) st.push_W *= it.force_max / pn;
  }
  Vector3 f = it.stiffness * (target_W - p_now_W) - it.damping * v_now_W + st.push_W;
  const double fn = f.norm();
  if (fn > st.force_limit) f *= st.force_limit / fn;
  return f;
}

}  // namespace kitt::sim
