// libFuzzer target for every kitt LCM message: the lcm-gen decoders of the 12 types in lcmtypes/
// and kitt's validators behind them. The first input byte picks the type (modulo 12), the rest is
// the message after the 8-byte fingerprint (the harness prepends the right one, so every input
// reaches the fields; the raw bytes are also decoded as they are).
//
// Invariants:
// - the generated decoder agrees with a reference walk of the .lcm definition (lcm_schema.hpp):
//   same length taken, or both fail; it never throws;
// - a decoded message has getEncodedSize() == the bytes taken and re-encodes to a message that
//   decodes to the same encoding whenever the walk accepts the re-encoding (strings with an
//   embedded NUL re-encode shorter: LCM strings are C strings; an outer array of empty arrays may
//   have decoded only thanks to trailing bytes);
// - lwr_status_t / lwr_command_t: codec::decodeStatusBytes / decodeCommandBytes (what the nodes
//   call) accept exactly what the walk accepts, on any bytes, and a long-lived message decodes
//   like a fresh one; codec::decodeStatus / decodeCommand accept only finite, sized, timed input,
//   leave the output untouched otherwise, and round-trip through the encoders;
// - demonstration_t: learner::fromMessage + validateDemonstration accept only what can be
//   learned, and an accepted one round-trips through the store's JSON format bit-exactly;
// - primitive_t / teach_command_t: a Controller takes or rejects them without throwing, and
//   then still commands finite positions within the joint limits (executing an accepted "ee"
//   primitive for a few steps);
// - sim_push_t: Simulator::makePush accepts only finite pushes on moving links.
//
// The decoders are lcm-gen 1.3.1's with kitt's bounds checks (cmake/KittLcmGuard.cmake: negative
// counts, counts beyond the message and string lengths < 1 fail; without them they threw or
// allocated without bound, fuzz/README.md LCM-1): every input is decoded and none may throw.
// KITT_FUZZ_LCM_REUSE=1 also decodes into one long-lived message per type, as the nodes do, and
// requires the same validator verdicts.

#include <cmath>
#include <cstring>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>
#include <vector>

#include "fuzz_util.hpp"
#include "kitt/codec/codec.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_codec.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/learner/learner_node.hpp"
#include "kitt/learner/model_file.hpp"
#include "kitt/learner_primitive_status_t.hpp"
#include "kitt/learner_status_t.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/sim_obstacle_t.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/sim_world_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/ttc_status_t.hpp"
#include "lcm_schema.hpp"

namespace {

using kitt::fuzz::check;
using kitt::fuzz::LcmSchema;

constexpr int kJoints = 7;

bool envFlag(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && std::strcmp(v, "1") == 0;
}

struct World {
  LcmSchema schema;
  kitt::core::KinematicModel model;
  std::unique_ptr<kitt::sim::Simulator> sim;
  kitt::core::JointVector home;
  bool reuse = envFlag("KITT_FUZZ_LCM_REUSE");

  World()
      : schema(LcmSchema::load(lcmFiles())),
        model(kitt::core::KinematicModel::fromUrdfFile(
            kitt::fuzz::sourcePath("robots/lwr4plus.urdf"), "link_0", "link_7")) {
    home.resize(kJoints);
    home << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
    sim = std::make_unique<kitt::sim::Simulator>(model, home);
  }

  static std::vector<std::string> lcmFiles() {
    std::vector<std::string> files;
    for (const char* t : {"lwr_status_t", "lwr_command_t", "lwr_fri_state_t", "sim_push_t",
                          "sim_obstacle_t", "sim_world_t", "teach_command_t", "ttc_status_t",
                          "demonstration_t", "primitive_t", "learner_primitive_status_t",
                          "learner_status_t"}) {
      files.push_back(kitt::fuzz::sourcePath(std::string("lcmtypes/") + t + ".lcm"));
    }
    return files;
  }

  kitt::core::RobotStatus homeStatus(int64_t utime) const {
    kitt::core::RobotStatus s;
    s.resize(kJoints);
    s.utime = utime;
    s.q = home;
    s.q_cmd = home;
    return s;
  }
};

World& world() {
  static World w;
  return w;
}

template <class M>
std::vector<uint8_t> encoded(const M& msg) {
  std::vector<uint8_t> out(static_cast<size_t>(msg.getEncodedSize()));
  const int n = msg.encode(out.data(), 0, static_cast<int>(out.size()));
  check(n >= 0, "encode of a decoded message failed");
  out.resize(static_cast<size_t>(n));
  return out;
}

bool allFinite(const kitt::core::JointVector& v) { return v.allFinite(); }

// --- validators per type -----------------------------------------------------------------------

void checkStatus(const kitt::lwr_status_t& msg, const kitt::lwr_status_t* reused) {
  using kitt::codec::DecodeStatus;
  for (const int n : {kJoints, msg.num_joints}) {
    if (n < 0 || n > kitt::core::kMaxJoints) continue;
    kitt::core::RobotStatus out;
    out.resize(3);
    out.utime = -77;
    const DecodeStatus st = kitt::codec::decodeStatus(msg, n, out);
    if (st != DecodeStatus::kOk) {
      check(out.utime == -77 && out.numJoints() == 3, "decodeStatus touched the output on reject");
    } else {
      check(out.numJoints() == n && out.utime == msg.utime && out.utime >= 0, "status fields");
      check(allFinite(out.q) && allFinite(out.qd) && allFinite(out.q_cmd) && allFinite(out.tau) &&
                allFinite(out.tau_cmd) && allFinite(out.tau_ext) && !out.q_ipo.array().isInf().any(),
            "decodeStatus accepted a non-finite value");
      kitt::lwr_status_t again;
      kitt::codec::encodeStatus(out, again);
      check(encoded(again) == encoded(msg), "encodeStatus(decodeStatus(m)) != m");
    }
    if (reused != nullptr) {
      kitt::core::RobotStatus other;
      check(kitt::codec::decodeStatus(*reused, n, other) == st,
            "decodeStatus differs on a reused message");
    }
  }
}

void checkCommand(const kitt::lwr_command_t& msg, const kitt::lwr_command_t* reused) {
  using kitt::codec::DecodeStatus;
  for (const int n : {kJoints, msg.num_joints, msg.num_torques}) {
    if (n < 0 || n > kitt::core::kMaxJoints) continue;
    kitt::core::JointCommand out;
    out.resize(3);
    out.utime = -77;
    const DecodeStatus st = kitt::codec::decodeCommand(msg, n, out);
    if (st != DecodeStatus::kOk) {
      check(out.utime == -77 && out.q.size() == 3, "decodeCommand touched the output on reject");
    } else {
      check(out.utime == msg.utime && out.utime >= 0, "command utime");
      check(out.has_position == (msg.num_joints > 0) && out.has_torque == (msg.num_torques > 0),
            "command content flags");
      check(out.has_position || out.has_torque, "command without content accepted");
      check(out.q.size() == n && out.tau.size() == n, "command sizes");
      check((!out.has_position || allFinite(out.q)) && (!out.has_torque || allFinite(out.tau)),
            "decodeCommand accepted a non-finite value");
      kitt::lwr_command_t again;
      kitt::codec::encodeCommand(out, again);
      check(encoded(again) == encoded(msg), "encodeCommand(decodeCommand(m)) != m");
    }
    if (reused != nullptr) {
      kitt::core::JointCommand other;
      check(kitt::codec::decodeCommand(*reused, n, other) == st,
            "decodeCommand differs on a reused message");
    }
  }
}

void checkDemonstration(const kitt::demonstration_t& msg, const kitt::demonstration_t* reused) {
  using kitt::learner::Demonstration;
  const Demonstration d = kitt::learner::fromMessage(msg);
  const int T = std::max(msg.num_samples, 0);
  const int D = std::max(msg.num_dims, 0);
  check(d.t.size() == T && d.position.rows() == D && d.position.cols() == T, "fromMessage sizes");
  for (const int states : {1, 7}) {
    const std::string problem = kitt::learner::validateDemonstration(d, states);
    if (reused != nullptr) {
      check(kitt::learner::validateDemonstration(kitt::learner::fromMessage(*reused), states) ==
                problem,
            "validateDemonstration differs on a reused message");
    }
    if (!problem.empty()) continue;
    check(T >= std::max(states, 2) && D >= 1 && !d.primitive.empty(), "accepted sizes");
    check(d.t.allFinite() && d.position.allFinite(), "accepted a non-finite sample");
    for (int k = 1; k < T; ++k) check(d.t(k) > d.t(k - 1), "accepted non-increasing time");
    check(std::isfinite(d.sample_period) && d.sample_period > 0.0, "accepted sample period");
    const kitt::learner::Sequence s = kitt::learner::toSequence(d);
    check(s.t(0) == 0.0 && s.x.cols() == T, "toSequence");
    std::string text;
    try {
      text = kitt::learner::formatDemonstrationJson(d, 42);
    } catch (const nlohmann::json::type_error& e) {
      // Only strings that are not UTF-8 cannot be stored (the node reports "not taken").
      check(e.id == 316, "formatDemonstrationJson failed for another reason than UTF-8");
      continue;
    }
    uint64_t seq = 0;
    Demonstration back;
    try {
      back = kitt::learner::parseDemonstrationJson(text, "fuzz", &seq);
    } catch (const std::exception& e) {
      kitt::fuzz::unexpected("parseDemonstrationJson(formatDemonstrationJson(d))", e.what());
    }
    check(seq == 42 && back.id == d.id && back.primitive == d.primitive && back.kind == d.kind &&
              back.dim_names == d.dim_names,
          "demonstration JSON round trip: identity");
    check(back.t.size() == d.t.size() && back.position.rows() == d.position.rows() &&
              back.position.cols() == d.position.cols() &&
              std::memcmp(back.t.data(), d.t.data(), sizeof(double) * static_cast<size_t>(T)) ==
                  0 &&
              std::memcmp(back.position.data(), d.position.data(),
                          sizeof(double) * static_cast<size_t>(T) * static_cast<size_t>(D)) == 0,
          "demonstration JSON round trip: samples not bit-exact");
  }
}

// A few steps of @p c at the home pose; the commands must stay finite and within the limits.
void stepAndCheck(kitt::controller::Controller& c, int steps, int64_t& utime) {
  const World& w = world();
  kitt::controller::ControllerOutput out;
  for (int k = 0; k < steps; ++k) {
    utime += 1000;
    c.step(w.homeStatus(utime), out);
    if (out.command.has_position) {
      check(allFinite(out.command.q), "controller commanded a non-finite position");
      check(kitt::core::withinPositionLimits(w.model, out.command.q),
            "controller commanded a position outside the joint limits");
    }
    if (out.command.has_torque) check(allFinite(out.command.tau), "non-finite torque command");
  }
}

std::unique_ptr<kitt::controller::Controller> freshController(int64_t& utime) {
  auto c = std::make_unique<kitt::controller::Controller>(
      world().model, kitt::controller::defaultParams(kJoints));
  stepAndCheck(*c, 1, utime);
  return c;
}

void checkPrimitive(const kitt::primitive_t& msg, const kitt::primitive_t* reused) {
  int64_t utime = 0;
  auto c = freshController(utime);
  bool taken = false;
  try {
    taken = setPrimitive(*c, msg);
  } catch (const std::exception& e) {
    kitt::fuzz::unexpected("controller::setPrimitive", e.what());
  }
  if (reused != nullptr) {
    int64_t t2 = 0;
    auto c2 = freshController(t2);
    check(setPrimitive(*c2, *reused) == taken, "setPrimitive differs on a reused message");
  }
  if (!taken) return;
  check(msg.dim == 3 && msg.num_samples >= 2 && std::isfinite(msg.sample_period) &&
            msg.sample_period > 0.0,
        "setPrimitive accepted a malformed primitive");
  if (msg.name != "ee") return;
  // Execute it, in position mode and in impedance mode (torques).
  for (const bool impedance : {false, true}) {
    if (impedance) {
      utime = 0;
      c = freshController(utime);
      setPrimitive(*c, msg);
    }
    kitt::teach_command_t exec;
    exec.command = kitt::teach_command_t::EXECUTE;
    if (impedance) {
      exec.param_names = {"impedance"};
      exec.param_values = {1.0};
    }
    exec.num_params = static_cast<int32_t>(exec.param_names.size());
    check(applyCommand(*c, exec) == kitt::controller::CommandResult::kOk, "EXECUTE refused");
    stepAndCheck(*c, 5, utime);
  }
}

void checkTeachCommand(const kitt::teach_command_t& msg, const kitt::teach_command_t* reused) {
  int64_t utime = 0;
  auto c = freshController(utime);
  kitt::controller::CommandResult r{};
  try {
    r = applyCommand(*c, msg);
  } catch (const std::exception& e) {
    kitt::fuzz::unexpected("controller::applyCommand", e.what());
  }
  if (reused != nullptr) {
    int64_t t2 = 0;
    auto c2 = freshController(t2);
    check(applyCommand(*c2, *reused) == r, "applyCommand differs on a reused message");
  }
  stepAndCheck(*c, 3, utime);
}

void checkPush(const kitt::sim_push_t& msg) {
  const World& w = world();
  const kitt::core::Vector3 p(msg.point[0], msg.point[1], msg.point[2]);
  const kitt::core::Vector3 f(msg.force[0], msg.force[1], msg.force[2]);
  kitt::sim::Push out;
  if (!w.sim->makePush(msg.link, p, f, msg.duration, out)) return;
  check(out.body >= 1 && out.body <= kJoints, "push body");
  check(out.p_BP.allFinite() && out.f_W.allFinite() && std::isfinite(out.duration) &&
            out.duration > 0.0,
        "makePush accepted a non-finite push");
}

// --- the generic part --------------------------------------------------------------------------

template <class M>
const M* reusedDecode(const std::vector<uint8_t>& wire) {
  static M msg;  // one long-lived message per type, as the nodes keep them
  return msg.decode(wire.data(), 0, static_cast<int>(wire.size())) >= 0 ? &msg : nullptr;
}

template <class M, class Validate>
void fuzzType(const char* name, const uint8_t* body, size_t size, Validate validate) {
  World& w = world();
  static const int schema_index = w.schema.find(name);
  check(schema_index >= 0, "type missing from the schema");
  const int n = static_cast<int>(size);

  std::vector<uint8_t> wire(8 + size);
  const uint64_t hash = static_cast<uint64_t>(M::getHash());
  for (int i = 0; i < 8; ++i) wire[static_cast<size_t>(i)] = static_cast<uint8_t>(hash >> (56 - 8 * i));
  if (size > 0) std::memcpy(wire.data() + 8, body, size);

  const LcmSchema::Result ref = w.schema.walk(schema_index, body, n);
  // kitt's byte decoders (the nodes' entry for the 1 kHz messages) take any bytes: they accept
  // exactly what decodes and never resize beyond the bytes.
  if constexpr (std::is_same_v<M, kitt::lwr_status_t> || std::is_same_v<M, kitt::lwr_command_t>) {
    static M reused_msg;
    bool ok = false;
    if constexpr (std::is_same_v<M, kitt::lwr_status_t>) {
      ok = kitt::codec::decodeStatusBytes(wire.data(), wire.size(), reused_msg);
    } else {
      ok = kitt::codec::decodeCommandBytes(wire.data(), wire.size(), reused_msg);
    }
    check(ok == (ref.walk == LcmSchema::Walk::kOk), "byte decoder and .lcm walk disagree");
    if (ok) {
      M fresh;
      check(fresh.decode(wire.data(), 0, static_cast<int>(wire.size())) >= 0 &&
                encoded(fresh) == encoded(reused_msg),
            "byte decoder into a reused message differs from a fresh decode");
    }
  }
  M msg;
  int got = -1;
  try {
    got = msg.decode(wire.data(), 0, static_cast<int>(wire.size()));
    // Without the right fingerprint nothing decodes.
    if (size < 8 || std::memcmp(body, wire.data(), 8) != 0) {
      M other;
      check(other.decode(body, 0, n) < 0, "decoded without the right fingerprint");
    }
  } catch (const std::exception& e) {
    kitt::fuzz::unexpected(name, e.what());
  }
  if (ref.walk == LcmSchema::Walk::kOk) {
    check(got == 8 + ref.length, "decoder and .lcm walk disagree on the length");
  } else {
    check(got < 0, "decoder accepted what the .lcm walk rejects");
    return;
  }
  check(msg.getEncodedSize() == got, "getEncodedSize differs from the decoded length");
  const std::vector<uint8_t> once = encoded(msg);
  check(once.size() <= static_cast<size_t>(got), "re-encoding is longer than the input");
  // The re-encoding decodes as the walk says. It may fail where the input decoded: the bounds
  // check compares an array count with the bytes left, and an outer array of empty arrays (e.g.
  // position[n][0]) takes no bytes, so a message that passed only thanks to trailing bytes (or to
  // a string shortened at an embedded NUL, LCM-3) is refused once re-encoded without them.
  const LcmSchema::Result again =
      w.schema.walk(schema_index, once.data() + 8, static_cast<int>(once.size()) - 8);
  M back;
  const int back_got = back.decode(once.data(), 0, static_cast<int>(once.size()));
  if (again.walk == LcmSchema::Walk::kOk) {
    check(back_got == static_cast<int>(once.size()), "re-encoded message does not decode");
    check(encoded(back) == once, "encode(decode(encode(m))) != encode(m)");
  } else {
    check(back_got < 0, "re-encoding: decoder accepted what the .lcm walk rejects");
  }

  const M* reused = w.reuse ? reusedDecode<M>(wire) : nullptr;
  validate(msg, reused);
}

template <class M>
void noValidator(const M&, const M*) {}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const uint8_t* body = data + 1;
  const size_t n = size - 1;
  switch (data[0] % 12) {
    case 0: fuzzType<kitt::lwr_status_t>("lwr_status_t", body, n, checkStatus); break;
    case 1: fuzzType<kitt::lwr_command_t>("lwr_command_t", body, n, checkCommand); break;
    case 2:
      fuzzType<kitt::lwr_fri_state_t>("lwr_fri_state_t", body, n,
                                      noValidator<kitt::lwr_fri_state_t>);
      break;
    case 3:
      fuzzType<kitt::sim_push_t>("sim_push_t", body, n,
                                 [](const kitt::sim_push_t& m, const kitt::sim_push_t*) {
                                   checkPush(m);
                                 });
      break;
    case 4:
      fuzzType<kitt::sim_obstacle_t>("sim_obstacle_t", body, n, noValidator<kitt::sim_obstacle_t>);
      break;
    case 5: fuzzType<kitt::sim_world_t>("sim_world_t", body, n, noValidator<kitt::sim_world_t>); break;
    case 6:
      fuzzType<kitt::teach_command_t>("teach_command_t", body, n, checkTeachCommand);
      break;
    case 7: fuzzType<kitt::ttc_status_t>("ttc_status_t", body, n, noValidator<kitt::ttc_status_t>); break;
    case 8:
      fuzzType<kitt::demonstration_t>("demonstration_t", body, n, checkDemonstration);
      break;
    case 9: fuzzType<kitt::primitive_t>("primitive_t", body, n, checkPrimitive); break;
    case 10:
      fuzzType<kitt::learner_primitive_status_t>("learner_primitive_status_t", body, n,
                                                 noValidator<kitt::learner_primitive_status_t>);
      break;
    default:
      fuzzType<kitt::learner_status_t>("learner_status_t", body, n,
                                       noValidator<kitt::learner_status_t>);
      break;
  }
  return 0;
}
