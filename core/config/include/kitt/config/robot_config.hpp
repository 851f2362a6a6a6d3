#pragma once
/// @file
/// The robot configuration (robots/lwr4plus.yaml, robots/test_arm7.yaml, a scenario's
/// robot_task.yaml): which URDF, which chain of it, the home pose, and the tool on the flange
/// with the KRC's $TOOL / $LOAD that must match it. One loader for every process (kitt-sim,
/// kitt-controller, kitt-fri, kitt-console): loadArm() joins the tool to the URDF chain, so the
/// tool's mass is in every model's dynamics and the TCP is the chain's tip. Setup only: not
/// RT-safe.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "kitt/core/kinematics.hpp"
#include "kitt/core/types.hpp"

namespace kitt::config {

/// A rigid tool on the flange (`tool:` block). Frames: F the tip link (the flange), T the TCP.
struct ToolConfig {
  std::string name = "tool";                        ///< for messages
  double mass = 0.0;                                ///< kg, [0, 20] (the LWR 4+ carries 7 kg)
  core::Vector3 com_F = core::Vector3::Zero();      ///< m, centre of mass in F
  /// kg m^2 about the centre of mass, F's axes: ixx, iyy, izz, ixy, ixz, iyz.
  std::array<double, 6> inertia{};
  core::Vector3 tcp_xyz_F = core::Vector3::Zero();  ///< m, TCP origin in F
  core::Vector3 tcp_rpy_F = core::Vector3::Zero();  ///< rad, TCP orientation in F (URDF rpy)
};

/// The KRC's tool and load data in KRL's units: $TOOL = {X, Y, Z mm; A, B, C deg} (A about z,
/// B about y, C about x, in that order), $LOAD = {M kg; CM = {X, Y, Z mm; A, B, C deg}: the
/// centre of mass and the principal axes in the flange frame; J = {X, Y, Z kg m^2}: the principal
/// moments}.
struct KrcToolLoad {
  std::array<double, 6> tool{};     ///< X Y Z (mm) A B C (deg)
  double load_mass = 0.0;           ///< kg
  std::array<double, 6> load_cm{};  ///< X Y Z (mm) A B C (deg)
  std::array<double, 3> load_j{};   ///< kg m^2
};

/// The cell's limits (`limits:` block): what the driver and the controller may use at most.
/// Unset fields leave the processes' own defaults and options.
struct CellLimits {
  std::optional<double> velocity_scale;       ///< (0, 1]: kitt-fri's step limit, the controller's cap
  std::optional<double> limit_margin_deg;     ///< [0, 10] deg: kitt-fri --limit-margin
  std::optional<double> ext_torque_fraction;  ///< (0, 1]: kitt-fri --ext-torque-fraction
  std::optional<double> torque_fraction;      ///< [0, 1]: kitt-fri --torque-fraction
  std::optional<double> max_stiffness;        ///< (0, 5000] Nm/rad: kitt-fri --max-stiffness
};

/// Contents of a robot configuration file.
struct RobotConfig {
  std::string path;          ///< the file, for messages
  std::string urdf;          ///< path; a relative one in the file is taken from the file's folder
  std::string base_link;     ///< base frame of the chain = the world frame of every kitt message
  std::string tip_link;      ///< the flange
  std::vector<double> home;  ///< rad, one per joint of the chain (the simulator's start pose)
  std::optional<ToolConfig> tool;  ///< `tool:`, when given
  std::optional<KrcToolLoad> krc;  ///< `krc:`, what is set on the KRC (checked against tool)
  CellLimits limits;               ///< `limits:`
};

/// Loads a robot configuration: keys urdf, base_link, tip_link (strings), home (a list of
/// finite angles, rad), and optionally tool {name, mass, com, inertia, tcp: {xyz, rpy}} and krc
/// {tool: [X Y Z A B C], load: {mass, cm: [X Y Z A B C], j: [X Y Z]}}. A krc block must match
/// the tool's KRC values (krcValues) within 1 mm, 0.1 deg, 0.01 kg and 1e-4 kg m^2.
/// @throws core::ConfigError naming the file, the key, the value and the limit.
RobotConfig loadRobotConfig(const std::string& path);

/// The KRC's $TOOL and $LOAD for @p tool (the values to set on the KRC).
KrcToolLoad krcValues(const ToolConfig& tool);

/// "$TOOL = {X 0.0, Y ...}\n$LOAD = {M ..., CM {...}, J {...}}" for kitt-info and the runbook.
std::string formatKrc(const KrcToolLoad& values);

/// The arm's model: the URDF (@p urdf_override or the configuration's) from base to tip
/// (overrides when not empty) with the configuration's tool joined at the tip as fixed links
/// "kitt_tool" (its inertia, lumped into the last body) and "kitt_tcp" (the new tip). Without a
/// tool, KinematicModel::fromUrdfFile. @throws core::ConfigError as fromUrdfFile, and when the
/// URDF already has those link names or no </robot>.
core::KinematicModel loadArm(const RobotConfig& config, const std::string& urdf_override = "",
                             const std::string& base_override = "",
                             const std::string& tip_override = "");

}  // namespace kitt::config
