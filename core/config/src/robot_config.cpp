#include "kitt/config/robot_config.hpp"

#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "kitt/core/check.hpp"

namespace kitt::config {

namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

[[noreturn]] void fail(const std::string& path, const std::string& field, const std::string& value,
                       const std::string& limit) {
  throw core::ConfigError("robot config '" + path + "': " + field + " = " + value +
                          ": expected " + limit);
}

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

double number(const std::string& path, const YAML::Node& n, const std::string& field) {
  double v = std::numeric_limits<double>::quiet_NaN();
  try {
    if (n && n.IsScalar()) v = n.as<double>();
  } catch (const YAML::Exception&) {
    v = std::numeric_limits<double>::quiet_NaN();
  }
  if (!std::isfinite(v)) {
    fail(path, field, n && n.IsScalar() ? "'" + n.Scalar() + "'" : "(missing)", "a finite number");
  }
  return v;
}

template <size_t N>
std::array<double, N> numbers(const std::string& path, const YAML::Node& n,
                              const std::string& field) {
  if (!n || !n.IsSequence() || n.size() != N) {
    fail(path, field, n && n.IsSequence() ? std::to_string(n.size()) + " values" : "(not a list)",
         "a list of " + std::to_string(N) + " numbers");
  }
  std::array<double, N> out{};
  for (size_t i = 0; i < N; ++i) out[i] = number(path, n[i], field + "[" + std::to_string(i) + "]");
  return out;
}

void onlyKeys(const std::string& path, const YAML::Node& n, const std::string& field,
              const std::vector<std::string>& keys) {
  for (const auto& kv : n) {
    const std::string k = kv.first.Scalar();
    bool known = false;
    for (const std::string& key : keys) known = known || key == k;
    if (!known) {
      std::string list;
      for (const std::string& key : keys) list += (list.empty() ? "" : ", ") + key;
      fail(path, field + "." + k, "(unknown key)", "one of " + list);
    }
  }
}

ToolConfig parseTool(const std::string& path, const YAML::Node& t) {
  if (!t.IsMap()) fail(path, "tool", "(not a map)", "a map of name, mass, com, inertia, tcp");
  onlyKeys(path, t, "tool", {"name", "mass", "com", "inertia", "tcp"});
  ToolConfig tool;
  if (t["name"]) tool.name = t["name"].Scalar();
  tool.mass = number(path, t["mass"], "tool.mass");
  if (!(tool.mass >= 0.0 && tool.mass <= 20.0)) {
    fail(path, "tool.mass", num(tool.mass) + " kg", "[0, 20] kg");
  }
  const auto com = numbers<3>(path, t["com"], "tool.com");
  tool.com_F = core::Vector3(com[0], com[1], com[2]);
  if (tool.com_F.norm() > 1.0) fail(path, "tool.com", num(tool.com_F.norm()) + " m from the flange", "within 1 m");
  tool.inertia = numbers<6>(path, t["inertia"], "tool.inertia");
  const auto& I = tool.inertia;
  core::Matrix3 M;
  M << I[0], I[3], I[4], I[3], I[1], I[5], I[4], I[5], I[2];
  const Eigen::SelfAdjointEigenSolver<core::Matrix3> es(M);
  const core::Vector3 e = es.eigenvalues();
  if (tool.mass > 0.0 && (e(0) < 0.0 || e(0) + e(1) < e(2) - 1e-12)) {
    fail(path, "tool.inertia", "principal moments " + num(e(0)) + ", " + num(e(1)) + ", " + num(e(2)),
         "a physical inertia (positive semi-definite, each moment at most the sum of the others)");
  }
  const YAML::Node tcp = t["tcp"];
  if (tcp) {
    if (!tcp.IsMap()) fail(path, "tool.tcp", "(not a map)", "a map of xyz (m) and rpy (rad)");
    onlyKeys(path, tcp, "tool.tcp", {"xyz", "rpy"});
    if (tcp["xyz"]) {
      const auto xyz = numbers<3>(path, tcp["xyz"], "tool.tcp.xyz");
      tool.tcp_xyz_F = core::Vector3(xyz[0], xyz[1], xyz[2]);
    }
    if (tcp["rpy"]) {
      const auto rpy = numbers<3>(path, tcp["rpy"], "tool.tcp.rpy");
      tool.tcp_rpy_F = core::Vector3(rpy[0], rpy[1], rpy[2]);
    }
    if (tool.tcp_xyz_F.norm() > 1.0) {
      fail(path, "tool.tcp.xyz", num(tool.tcp_xyz_F.norm()) + " m from the flange", "within 1 m");
    }
  }
  return tool;
}

KrcToolLoad parseKrc(const std::string& path, const YAML::Node& k) {
  if (!k.IsMap()) fail(path, "krc", "(not a map)", "a map of tool and load");
  onlyKeys(path, k, "krc", {"tool", "load"});
  KrcToolLoad v;
  v.tool = numbers<6>(path, k["tool"], "krc.tool");
  const YAML::Node load = k["load"];
  if (!load || !load.IsMap()) fail(path, "krc.load", "(missing)", "a map of mass, cm, j");
  onlyKeys(path, load, "krc.load", {"mass", "cm", "j"});
  v.load_mass = number(path, load["mass"], "krc.load.mass");
  v.load_cm = numbers<6>(path, load["cm"], "krc.load.cm");
  v.load_j = numbers<3>(path, load["j"], "krc.load.j");
  return v;
}

// KUKA's A, B, C (deg) of a rotation: R = Rz(A) Ry(B) Rx(C).
std::array<double, 3> kukaAbc(const core::Matrix3& R) {
  const double b = std::atan2(-R(2, 0), std::hypot(R(0, 0), R(1, 0)));
  double a = std::atan2(R(1, 0), R(0, 0));
  double c = std::atan2(R(2, 1), R(2, 2));
  if (std::hypot(R(0, 0), R(1, 0)) < 1e-9) {
    // B = +-90 deg: only A - C (or A + C) is defined; take A = 0.
    a = 0.0;
    c = std::atan2(-R(1, 2), R(1, 1));
  }
  // + 0.0: no "-0.0" in what the operator reads.
  return {a * 180.0 / kPi + 0.0, b * 180.0 / kPi + 0.0, c * 180.0 / kPi + 0.0};
}

core::Matrix3 rpyMatrix(const core::Vector3& rpy) {
  return (Eigen::AngleAxisd(rpy(2), core::Vector3::UnitZ()) *
          Eigen::AngleAxisd(rpy(1), core::Vector3::UnitY()) *
          Eigen::AngleAxisd(rpy(0), core::Vector3::UnitX()))
      .toRotationMatrix();
}

void checkKrc(const std::string& path, const ToolConfig& tool, const KrcToolLoad& set) {
  const KrcToolLoad want = krcValues(tool);
  const char* axes[6] = {"X", "Y", "Z", "A", "B", "C"};
  auto compare = [&](const std::string& field, const std::string& krl, double given, double wanted,
                     double tol, const char* unit) {
    double d = given - wanted;
    if (std::string(unit) == "deg") d = std::remainder(d, 360.0);
    if (std::fabs(d) > tol) {
      fail(path, field, num(given) + " " + unit,
           num(wanted) + " " + unit + " within " + num(tol) + " (set " + krl + " = " +
               num(wanted) + " on the KRC to match tool '" + tool.name + "')");
    }
  };
  for (size_t i = 0; i < 6; ++i) {
    const bool mm = i < 3;
    compare("krc.tool[" + std::to_string(i) + "]", std::string("$TOOL.") + axes[i], set.tool[i],
            want.tool[i], mm ? 1.0 : 0.1, mm ? "mm" : "deg");
  }
  compare("krc.load.mass", "$LOAD.M", set.load_mass, want.load_mass, 0.01, "kg");
  for (size_t i = 0; i < 6; ++i) {
    const bool mm = i < 3;
    // The principal axes' angles matter only when the moments differ.
    if (!mm && std::fabs(want.load_j[0] - want.load_j[1]) < 1e-4 &&
        std::fabs(want.load_j[1] - want.load_j[2]) < 1e-4) {
      continue;
    }
    compare("krc.load.cm[" + std::to_string(i) + "]", std::string("$LOAD.CM.") + axes[i],
            set.load_cm[i], want.load_cm[i], mm ? 1.0 : 0.1, mm ? "mm" : "deg");
  }
  for (size_t i = 0; i < 3; ++i) {
    compare("krc.load.j[" + std::to_string(i) + "]", std::string("$LOAD.J.") + axes[i],
            set.load_j[i], want.load_j[i], 1e-4, "kg m^2");
  }
}

}  // namespace

KrcToolLoad krcValues(const ToolConfig& tool) {
  KrcToolLoad v;
  const auto abc = kukaAbc(rpyMatrix(tool.tcp_rpy_F));
  for (int i = 0; i < 3; ++i) v.tool[static_cast<size_t>(i)] = tool.tcp_xyz_F(i) * 1e3;
  for (int i = 0; i < 3; ++i) v.tool[static_cast<size_t>(3 + i)] = abc[static_cast<size_t>(i)];
  v.load_mass = tool.mass;
  for (int i = 0; i < 3; ++i) v.load_cm[static_cast<size_t>(i)] = tool.com_F(i) * 1e3;
  const auto& I = tool.inertia;
  core::Matrix3 M;
  M << I[0], I[3], I[4], I[3], I[1], I[5], I[4], I[5], I[2];
  const Eigen::SelfAdjointEigenSolver<core::Matrix3> es(M);
  core::Matrix3 R = core::Matrix3::Identity();
  core::Vector3 e(I[0], I[1], I[2]);
  if (std::fabs(I[3]) + std::fabs(I[4]) + std::fabs(I[5]) != 0.0) {
    // Principal axes, each assigned to the flange axis it is closest to (so the KRC's J X, Y, Z
    // are about the flange's x, y, z as far as the tool allows, and A, B, C stay small).
    const core::Matrix3 V = es.eigenvectors();
    bool used[3] = {false, false, false};
    for (int axis = 0; axis < 3; ++axis) {
      int best = -1;
      for (int k = 0; k < 3; ++k) {
        if (!used[k] && (best < 0 || std::fabs(V(axis, k)) > std::fabs(V(axis, best)))) best = k;
      }
      used[best] = true;
      R.col(axis) = V(axis, best) < 0.0 ? core::Vector3(-V.col(best)) : core::Vector3(V.col(best));
      e(axis) = es.eigenvalues()(best);
    }
    if (R.determinant() < 0.0) R.col(2) = -R.col(2);
  }
  const auto cm_abc = kukaAbc(R);
  for (int i = 0; i < 3; ++i) v.load_cm[static_cast<size_t>(3 + i)] = cm_abc[static_cast<size_t>(i)];
  for (int i = 0; i < 3; ++i) v.load_j[static_cast<size_t>(i)] = e(i);
  return v;
}

std::string formatKrc(const KrcToolLoad& v) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(1);
  os << "$TOOL = {X " << v.tool[0] << ", Y " << v.tool[1] << ", Z " << v.tool[2] << ", A "
     << v.tool[3] << ", B " << v.tool[4] << ", C " << v.tool[5] << "}\n";
  os << std::setprecision(3) << "$LOAD = {M " << v.load_mass << ", CM {X " << std::setprecision(1)
     << v.load_cm[0] << ", Y " << v.load_cm[1] << ", Z " << v.load_cm[2] << ", A " << v.load_cm[3]
     << ", B " << v.load_cm[4] << ", C " << v.load_cm[5] << "}, J {X " << std::setprecision(5)
     << v.load_j[0] << ", Y " << v.load_j[1] << ", Z " << v.load_j[2] << "}}\n";
  return os.str();
}

core::KinematicModel loadArm(const RobotConfig& config, const std::string& urdf_override,
                             const std::string& base_override, const std::string& tip_override) {
  const std::string urdf = urdf_override.empty() ? config.urdf : urdf_override;
  const std::string base = base_override.empty() ? config.base_link : base_override;
  const std::string tip = tip_override.empty() ? config.tip_link : tip_override;
  if (!config.tool) return core::KinematicModel::fromUrdfFile(urdf, base, tip);
  std::ifstream in(urdf);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) throw core::ConfigError("cannot read the URDF '" + urdf + "'");
  std::string xml = text.str();
  const size_t end = xml.rfind("</robot>");
  if (end == std::string::npos) throw core::ConfigError(urdf + ": no </robot>");
  for (const char* name : {"kitt_tool", "kitt_tcp"}) {
    if (xml.find("'" + std::string(name) + "'") != std::string::npos ||
        xml.find('"' + std::string(name) + '"') != std::string::npos) {
      throw core::ConfigError(urdf + ": already has a link or joint named " + std::string(name) +
                              " (the names loadArm gives the tool of '" + config.path + "')");
    }
  }
  const ToolConfig& t = *config.tool;
  std::ostringstream add;
  add << std::setprecision(17);
  // Single-quoted XML attributes.
  add << "<link name='kitt_tool'><inertial><origin xyz='" << t.com_F(0) << " " << t.com_F(1)
      << " " << t.com_F(2) << "' rpy='0 0 0'/><mass value='" << t.mass << "'/><inertia ixx='"
      << t.inertia[0] << "' iyy='" << t.inertia[1] << "' izz='" << t.inertia[2] << "' ixy='"
      << t.inertia[3] << "' ixz='" << t.inertia[4] << "' iyz='" << t.inertia[5]
      << "'/></inertial></link>\n";
  add << "<joint name='kitt_tool' type='fixed'><parent link='" << tip
      << "'/><child link='kitt_tool'/><origin xyz='0 0 0' rpy='0 0 0'/></joint>\n";
  add << "<link name='kitt_tcp'/>\n";
  add << "<joint name='kitt_tcp' type='fixed'><parent link='kitt_tool'/><child "
         "link='kitt_tcp'/><origin xyz='"
      << t.tcp_xyz_F(0) << " " << t.tcp_xyz_F(1) << " " << t.tcp_xyz_F(2) << "' rpy='"
      << t.tcp_rpy_F(0) << " " << t.tcp_rpy_F(1) << " " << t.tcp_rpy_F(2) << "'/></joint>\n";
  xml.insert(end, add.str());
  return core::KinematicModel::fromUrdfString(xml, base, "kitt_tcp",
                                              urdf + " + tool '" + t.name + "' of " + config.path);
}

RobotConfig loadRobotConfig(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw core::ConfigError("robot config '" + path + "' cannot be read");
  } catch (const YAML::Exception& e) {
    throw core::ConfigError("robot config '" + path + "': not valid YAML: " + e.what());
  }
  auto text = [&](const char* key) {
    const YAML::Node n = root[key];
    if (!n || !n.IsScalar()) {
      throw core::ConfigError("robot config '" + path + "': " + key + ": expected a string");
    }
    return n.Scalar();
  };
  RobotConfig c;
  c.path = path;
  const fs::path urdf(text("urdf"));
  c.urdf = urdf.is_absolute() ? urdf.string() : (fs::path(path).parent_path() / urdf).string();
  c.base_link = text("base_link");
  c.tip_link = text("tip_link");
  const YAML::Node home = root["home"];
  if (!home || !home.IsSequence()) {
    throw core::ConfigError("robot config '" + path + "': home: expected a list of joint "
                            "angles (rad)");
  }
  for (size_t i = 0; i < home.size(); ++i) {
    double v = std::numeric_limits<double>::quiet_NaN();
    try {
      v = home[i].as<double>();
    } catch (const YAML::Exception&) {
      v = std::numeric_limits<double>::quiet_NaN();
    }
    if (!std::isfinite(v)) {
      const std::string given = home[i].IsScalar() ? "'" + home[i].Scalar() + "'" : "not a number";
      throw core::ConfigError("robot config '" + path + "': home[" + std::to_string(i) +
                              "] = " + given + ": expected a finite angle (rad)");
    }
    c.home.push_back(v);
  }
  if (root["tool"]) c.tool = parseTool(path, root["tool"]);
  if (const YAML::Node l = root["limits"]) {
    if (!l.IsMap()) fail(path, "limits", "(not a map)", "a map of the cell's limits");
    onlyKeys(path, l, "limits",
             {"velocity_scale", "limit_margin_deg", "ext_torque_fraction", "torque_fraction",
              "max_stiffness"});
    auto bounded = [&](const char* key, double lo, bool lo_open, double hi, const char* range,
                       std::optional<double>& out) {
      if (!l[key]) return;
      const double v = number(path, l[key], std::string("limits.") + key);
      if (!((lo_open ? v > lo : v >= lo) && v <= hi)) {
        fail(path, std::string("limits.") + key, num(v), range);
      }
      out = v;
    };
    bounded("velocity_scale", 0.0, true, 1.0, "(0, 1]", c.limits.velocity_scale);
    bounded("limit_margin_deg", 0.0, false, 10.0, "[0, 10] deg", c.limits.limit_margin_deg);
    bounded("ext_torque_fraction", 0.0, true, 1.0, "(0, 1]", c.limits.ext_torque_fraction);
    bounded("torque_fraction", 0.0, false, 1.0, "[0, 1]", c.limits.torque_fraction);
    bounded("max_stiffness", 0.0, true, 5000.0, "(0, 5000] Nm/rad", c.limits.max_stiffness);
  }
  if (root["krc"]) {
    if (!c.tool) fail(path, "krc", "(given)", "a tool block for the KRC values to match");
    c.krc = parseKrc(path, root["krc"]);
    checkKrc(path, *c.tool, *c.krc);
  }
  return c;
}

}  // namespace kitt::config
