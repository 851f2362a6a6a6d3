// Writes the generated seed corpora of the fuzz targets (run at build time by fuzz/CMakeLists.txt):
//   OUT/lcm_messages/   one valid message of each of the 12 types (and a few variants), as the
//                       message fuzzer reads them: type byte, then the encoding without the
//                       8-byte fingerprint
//   OUT/learner_model/  model files of a small fitted model (3 states) and of a refined version
//                       with a reference trajectory
//   OUT/learner_csv/    the learner's test CSVs, cut to 15 lines
//   OUT/sim_scenario/   the simulator's scenario files from scenarios/
// Usage: fuzz_seed_gen SOURCE_DIR OUT_DIR

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "kitt/core/kinematics.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/learner/demonstration.hpp"
#include "kitt/learner/generation.hpp"
#include "kitt/learner/hmm.hpp"
#include "kitt/learner/learner_node.hpp"
#include "kitt/learner/model_file.hpp"
#include "kitt/learner_status_t.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/sim_obstacle_t.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/sim_world_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/ttc_status_t.hpp"

namespace fs = std::filesystem;

namespace {

fs::path g_out;

void writeFile(const fs::path& path, const std::string& bytes) {
  fs::create_directories(path.parent_path());
  std::ofstream f(path, std::ios::binary);
  f << bytes;
  if (!f) throw std::runtime_error("cannot write " + path.string());
}

// Type indices of lcm_messages_fuzz.cpp (first byte modulo 12).
template <class M>
void message(int type, const std::string& name, const M& msg) {
  std::vector<uint8_t> buf(static_cast<size_t>(msg.getEncodedSize()));
  const int n = msg.encode(buf.data(), 0, static_cast<int>(buf.size()));
  if (n != static_cast<int>(buf.size())) throw std::runtime_error("encode failed: " + name);
  std::string bytes(1, static_cast<char>(type));
  bytes.append(reinterpret_cast<const char*>(buf.data()) + 8, buf.size() - 8);
  writeFile(g_out / "lcm_messages" / (name + ".bin"), bytes);
}

const std::vector<double> kHome = {0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0};

void lcmSeeds(const kitt::core::KinematicModel& model) {
  kitt::lwr_status_t status;
  status.utime = 1000;
  status.num_joints = 7;
  status.joint_position_measured = kHome;
  status.joint_velocity_estimated.assign(7, 0.01);
  status.joint_position_commanded = kHome;
  status.joint_position_ipo.assign(7, std::nan(""));
  status.joint_torque_measured.assign(7, 1.5);
  status.joint_torque_commanded.assign(7, 0.0);
  status.joint_torque_external.assign(7, -0.2);
  message(0, "lwr_status", status);

  kitt::lwr_command_t cmd;
  cmd.utime = 1000;
  cmd.num_joints = 7;
  cmd.joint_position = kHome;
  cmd.num_torques = 0;
  message(1, "lwr_command_position", cmd);
  cmd.num_joints = 0;
  cmd.joint_position.clear();
  cmd.num_torques = 7;
  cmd.joint_torque.assign(7, 0.5);
  message(1, "lwr_command_torque", cmd);

  kitt::lwr_fri_state_t fri{};
  fri.utime = 5;
  fri.fri_state = 2;
  fri.quality = 3;
  fri.cycle_time = 0.001;
  fri.wrench_frame = "TASKFRAME";
  fri.hold_reason = "start_guard";
  fri.tcp_orientation[0] = 1.0;
  message(2, "lwr_fri_state", fri);

  kitt::sim_push_t push{};
  push.utime = 7;
  push.link = "link_4";
  push.force[2] = 10.0;
  push.duration = 0.5;
  message(3, "sim_push", push);

  kitt::sim_obstacle_t obstacle{};
  obstacle.name = "pole";
  obstacle.kind = 1;
  obstacle.p0[0] = -0.3;
  obstacle.p1[0] = -0.3;
  obstacle.p1[2] = 0.9;
  obstacle.radius = 0.04;
  message(4, "sim_obstacle", obstacle);

  kitt::sim_world_t world{};
  world.utime = 9;
  world.num_obstacles = 2;
  world.obstacles = {obstacle, obstacle};
  world.obstacles[1].name = "ball";
  world.obstacles[1].kind = 0;
  world.num_links = 7;
  for (int i = 1; i <= 7; ++i) world.link_names.push_back("link_" + std::to_string(i));
  world.num_distances = 14;
  world.link_obstacle_distance.assign(14, 0.3);
  world.human_active = 1;
  world.human_link = "link_7";
  message(5, "sim_world", world);

  using T = kitt::teach_command_t;
  int seq = 1;
  for (const int8_t c : {T::TEACH, T::RECORD_START, T::RECORD_STOP, T::EXECUTE, T::STOP, T::HOME,
                         T::CLEAR_TARGETS, T::FIT, T::RESET}) {
    T teach{};
    teach.utime = 11;
    teach.sequence = seq++;
    teach.command = c;
    teach.primitive = c == T::RECORD_START || c == T::FIT ? "ee" : "";
    teach.num_params = 0;
    message(6, "teach_command_" + std::to_string(c), teach);
  }
  T set{};
  set.sequence = seq++;
  set.command = T::SET_PARAMS;
  set.param_names = {"fi", "fs", "hysteresis", "velocity_scale", "ttc_pole", "eta", "states"};
  set.param_values = {5.0, 15.0, 1.0, 0.5, 10.0, 0.5, 7.0};
  set.num_params = static_cast<int32_t>(set.param_names.size());
  message(6, "teach_command_set_params", set);
  T exec{};
  exec.sequence = seq++;
  exec.command = T::EXECUTE;
  exec.param_names = {"impedance"};
  exec.param_values = {1.0};
  exec.num_params = 1;
  message(6, "teach_command_execute_impedance", exec);

  kitt::ttc_status_t ttc{};
  ttc.utime = 13;
  ttc.mode = 4;
  ttc.num_stacks = 3;
  ttc.stack_names = {"ee", "ee+ic", "ic+ee"};
  ttc.weights = {0.2, 0.3, 0.5};
  ttc.contact_link = "link_4";
  ttc.primitive = "ee";
  message(7, "ttc_status", ttc);

  // Demonstrations and a primitive near the flange at home.
  kitt::core::KinematicData data(model);
  kitt::core::JointVector q(7);
  for (int i = 0; i < 7; ++i) q(i) = kHome[static_cast<size_t>(i)];
  kitt::core::forwardKinematics(model, data, q);
  const kitt::core::Vector3 tip = kitt::core::tipPose(model, data).translation();

  kitt::demonstration_t demo{};
  demo.utime = 15;
  demo.id = "ee-15";
  demo.primitive = "ee";
  demo.kind = kitt::demonstration_t::KIND_BATCH;
  demo.source = "seed";
  demo.correction_start = -1.0;
  demo.sample_period = 0.01;
  demo.num_samples = 10;
  demo.num_dims = 3;
  demo.dim_names = {"x", "y", "z"};
  for (int k = 0; k < 10; ++k) {
    demo.t.push_back(0.01 * k);
    demo.position.push_back({tip.x() + 0.01 * k, tip.y(), tip.z() - 0.005 * k});
  }
  message(8, "demonstration_batch", demo);
  demo.kind = kitt::demonstration_t::KIND_REFINEMENT;
  demo.id = "ee-16";
  demo.base_version = 1;
  demo.correction_start = 0.03;
  message(8, "demonstration_refinement", demo);

  kitt::primitive_t prim{};
  prim.utime = 17;
  prim.name = "ee";
  prim.version = 1;
  prim.num_states = 2;
  prim.num_mixtures = 1;
  prim.dim = 3;
  prim.num_transitions = 4;
  prim.priors = {1.0, 0.0};
  prim.transitions = {0.9, 0.1, 0.0, 1.0};
  prim.num_gaussians = 2;
  prim.cov_size = 9;
  prim.mixture_weights = {1.0, 1.0};
  prim.means = {{tip.x(), tip.y(), tip.z()}, {tip.x() + 0.05, tip.y(), tip.z()}};
  prim.covariances.assign(2, {1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4});
  prim.time_mean = {0.25, 0.75};
  prim.time_variance = {0.01, 0.01};
  prim.time_space_covariance.assign(2, {0.0, 0.0, 0.0});
  prim.state_durations = {0.5, 0.5};
  prim.phase_mean = {0.25, 0.75};
  prim.phase_variance = {0.01, 0.01};
  prim.phase_space_covariance.assign(2, {0.0, 0.0, 0.0});
  prim.phase_space_mean = prim.means;
  prim.state_weights = {0.5, 0.5};
  prim.duration = 0.2;
  prim.generation_method = "gmr";
  prim.sample_period = 0.01;
  prim.num_samples = 21;
  for (int k = 0; k < 21; ++k) {
    prim.position.push_back({tip.x() + 0.0025 * k, tip.y(), tip.z()});
    prim.velocity.push_back({0.25, 0.0, 0.0});
  }
  message(9, "primitive_ee", prim);
  prim.name = "link_4";
  prim.point_in_link[2] = 0.05;
  message(9, "primitive_link_4", prim);

  kitt::learner_primitive_status_t ps{};
  ps.name = "ee";
  ps.version = 3;
  ps.num_demonstrations = 5;
  ps.last_update_duration = 0.02;
  ps.last_error = "";
  message(10, "learner_primitive_status", ps);

  kitt::learner_status_t ls{};
  ls.utime = 19;
  ls.busy = 1;
  ls.event = "fit ee queued";
  ls.num_primitives = 2;
  ls.primitives = {ps, ps};
  ls.primitives[1].name = "link_4";
  message(11, "learner_status", ls);
}

std::string firstLines(const fs::path& path, int lines) {
  std::ifstream in(path, std::ios::binary);
  std::string out, line;
  for (int i = 0; i < lines && std::getline(in, line); ++i) out += line + "\n";
  return out;
}

void fileSeeds(const fs::path& source) {
  for (const auto& e : fs::directory_iterator(source / "tests/data/learner")) {
    if (e.path().extension() == ".csv") {
      writeFile(g_out / "learner_csv" / e.path().filename(), firstLines(e.path(), 15));
    }
  }
  for (const auto& e : fs::directory_iterator(source / "scenarios")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("sim_", 0) == 0 && e.path().extension() == ".yaml") {
      std::ifstream in(e.path(), std::ios::binary);
      std::stringstream ss;
      ss << in.rdbuf();
      writeFile(g_out / "sim_scenario" / name, ss.str());
    }
  }
}

void modelSeeds(const fs::path& source) {
  using namespace kitt::learner;
  std::vector<Sequence> seqs;
  for (int i = 1; i <= 3; ++i) {
    const fs::path csv = g_out / "tmp" / ("demo" + std::to_string(i) + ".csv");
    std::string text = firstLines(source / ("tests/data/learner/pick_place_" +
                                            std::to_string(i) + ".csv"),
                                  41);
    writeFile(csv, text);
    seqs.push_back(toSequence(readDemonstrationCsv(csv)));
  }
  fs::remove_all(g_out / "tmp");
  HmmConfig config;
  config.num_states = 3;
  config.max_iterations = 10;
  PrimitiveModel m;
  m.name = "ee";
  m.dim_names = {"x", "y", "z"};
  m.hmm = fit(config, seqs);
  m.demonstrations = {"demo1", "demo2", "demo3"};
  writeFile(g_out / "learner_model" / "fitted.json", formatModelJson(m));

  GenerationRequest request;
  request.num_samples = 12;
  Trajectory tr = generate(m.hmm, request);
  m.version = 2;
  m.origin = "refine";
  m.eta = 0.5;
  m.correction_start = 0.1;
  m.last_sequence = 7;
  m.reference = tr;
  writeFile(g_out / "learner_model" / "refined.json", formatModelJson(m));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: fuzz_seed_gen SOURCE_DIR OUT_DIR\n";
    return 2;
  }
  try {
    const fs::path source = argv[1];
    g_out = argv[2];
    const auto model = kitt::core::KinematicModel::fromUrdfFile(
        (source / "robots/lwr4plus.urdf").string(), "link_0", "link_7");
    lcmSeeds(model);
    fileSeeds(source);
    modelSeeds(source);
  } catch (const std::exception& e) {
    std::cerr << "fuzz_seed_gen: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
