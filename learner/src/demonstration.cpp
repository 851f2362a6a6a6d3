#include "kitt/learner/demonstration.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "kitt/core/check.hpp"

namespace kitt::learner {
namespace {

using core::ConfigError;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::vector<std::string_view> splitCells(std::string_view line) {
  std::vector<std::string_view> cells;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    cells.push_back(trim(line.substr(start, comma == std::string_view::npos ? line.npos
                                                                             : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return cells;
}

std::string fmt(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

std::string validateDemonstration(const Demonstration& demo, int num_states) {
  const auto D = demo.position.rows();
  const auto T = demo.position.cols();
  if (demo.primitive.empty()) return "empty primitive name";
  if (D < 1) return "no dimensions";
  if (!demo.dim_names.empty() && static_cast<Eigen::Index>(demo.dim_names.size()) != D) {
    return std::to_string(demo.dim_names.size()) + " dimension names for " + std::to_string(D) +
           " dimensions";
  }
  if (demo.t.size() != T) {
    return std::to_string(demo.t.size()) + " times for " + std::to_string(T) + " samples";
  }
  if (T < std::max(num_states, 2)) {
    return std::to_string(T) + " samples, fewer than the " + std::to_string(num_states) +
           " states";
  }
  if (!std::isfinite(demo.sample_period) || !(demo.sample_period > 0.0)) {
    return "sample_period " + fmt(demo.sample_period) + " s, expected > 0";
  }
  // Every field the store writes must be finite: its JSON has no NaN, so a non-finite one would
  // be stored as null and the demonstration could not be read back.
  for (const double v : demo.point_in_link) {
    if (!std::isfinite(v)) return "point_in_link is not finite";
  }
  if (!std::isfinite(demo.correction_start)) return "correction_start is not finite";
  for (Eigen::Index k = 0; k < T; ++k) {
    if (!std::isfinite(demo.t(k))) return "sample " + std::to_string(k) + ": time is not finite";
    if (k > 0 && !(demo.t(k) > demo.t(k - 1))) {
      return "time not strictly increasing at sample " + std::to_string(k) + " (" +
             fmt(demo.t(k)) + " after " + fmt(demo.t(k - 1)) + ")";
    }
    for (Eigen::Index d = 0; d < D; ++d) {
      if (!std::isfinite(demo.position(d, k))) {
        const std::string name = demo.dim_names.empty()
                                     ? "dimension " + std::to_string(d)
                                     : demo.dim_names[static_cast<size_t>(d)];
        return "sample " + std::to_string(k) + ": " + name + " is " + fmt(demo.position(d, k));
      }
    }
  }
  if (demo.kind == DemonstrationKind::kRefinement) {
    if (demo.correction_start > demo.t(T - 1) - demo.t(0)) {
      return "correction_start " + fmt(demo.correction_start) + " s after the end (" +
             fmt(demo.t(T - 1) - demo.t(0)) + " s)";
    }
  }
  return "";
}

Sequence toSequence(const Demonstration& demo, double weight) {
  Sequence s;
  s.x = demo.position;
  s.t = demo.t.array() - demo.t(0);
  s.weight = weight;
  return s;
}

std::string readFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw ConfigError(path.string() + ": cannot open (" + std::strerror(errno) + ")");
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path.string() + ": read error");
  return ss.str();
}

Demonstration readDemonstrationCsv(const std::filesystem::path& path) {
  const std::string file = path.string();
  if (!std::filesystem::exists(path)) throw ConfigError(file + ": no such file");
  if (std::filesystem::is_directory(path)) throw ConfigError(file + ": is a directory");
  const std::string text = readFile(path);
  Demonstration demo;
  demo.id = path.filename().string();
  demo.source = file;
  std::vector<double> times;
  std::vector<double> values;
  size_t columns = 0;
  int line_no = 0;
  int header_line = 0;
  size_t pos = 0;
  while (pos <= text.size()) {
    const size_t nl = text.find('\n', pos);
    const std::string_view line =
        std::string_view(text).substr(pos, nl == std::string::npos ? text.npos : nl - pos);
    pos = nl == std::string::npos ? text.size() + 1 : nl + 1;
    ++line_no;
    if (trim(line).empty()) continue;
    const std::string where = file + ":" + std::to_string(line_no) + ": ";
    const std::vector<std::string_view> cells = splitCells(line);
    if (header_line == 0) {
      header_line = line_no;
      if (cells.front() != "t") {
        throw ConfigError(where + "header: first column must be 't', got '" +
                          std::string(cells.front()) + "'");
      }
      if (cells.size() < 2) throw ConfigError(where + "header: no dimension columns after 't'");
      for (size_t c = 1; c < cells.size(); ++c) {
        if (cells[c].empty()) {
          throw ConfigError(where + "header: column " + std::to_string(c + 1) + " has no name");
        }
        demo.dim_names.emplace_back(cells[c]);
      }
      columns = cells.size();
      continue;
    }
    if (cells.size() != columns) {
      throw ConfigError(where + "expected " + std::to_string(columns) + " cells (as the header), got " +
                        std::to_string(cells.size()));
    }
    for (size_t c = 0; c < cells.size(); ++c) {
      const std::string_view cell = cells[c];
      const std::string column = c == 0 ? "t" : demo.dim_names[c - 1];
      double v = 0.0;
      const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
      if (cell.empty() || ec != std::errc() || end != cell.data() + cell.size()) {
        throw ConfigError(where + "column '" + column + "': '" + std::string(cell) +
                          "' is not a number");
      }
      if (!std::isfinite(v)) {
        throw ConfigError(where + "column '" + column + "': " + std::string(cell) +
                          " is not finite");
      }
      if (c == 0) {
        if (!times.empty() && !(v > times.back())) {
          throw ConfigError(where + "time " + std::string(cell) + " does not increase (previous " +
                            fmt(times.back()) + ")");
        }
        times.push_back(v);
      } else {
        values.push_back(v);
      }
    }
  }
  if (header_line == 0) throw ConfigError(file + ":1: empty file (no header row)");
  if (times.empty()) throw ConfigError(file + ":" + std::to_string(header_line) + ": no samples");
  const auto T = static_cast<Eigen::Index>(times.size());
  const auto D = static_cast<Eigen::Index>(demo.dim_names.size());
  demo.t = Eigen::Map<const Vector>(times.data(), T);
  demo.position = Eigen::Map<const Matrix>(values.data(), D, T);
  if (T >= 2) {
    std::vector<double> steps(times.size() - 1);
    for (size_t k = 1; k < times.size(); ++k) steps[k - 1] = times[k] - times[k - 1];
    std::nth_element(steps.begin(), steps.begin() + static_cast<long>(steps.size() / 2), steps.end());
    demo.sample_period = steps[steps.size() / 2];
  }
  return demo;
}

std::vector<Demonstration> readDemonstrationCsvs(const std::vector<std::filesystem::path>& paths,
                                                 int num_states) {
  if (paths.empty()) throw ConfigError("no demonstration files given");
  std::vector<Demonstration> demos;
  for (const auto& p : paths) {
    Demonstration d = readDemonstrationCsv(p);
    const auto T = d.position.cols();
    if (T < std::max(num_states, 2)) {
      throw ConfigError(p.string() + ": " + std::to_string(T) + " samples, fewer than the " +
                        std::to_string(num_states) + " states");
    }
    if (!demos.empty() && d.dim_names != demos.front().dim_names) {
      auto join = [](const std::vector<std::string>& v) {
        std::string s;
        for (const auto& n : v) s += (s.empty() ? "" : ",") + n;
        return s;
      };
      throw ConfigError(p.string() + ":1: dimensions (" + join(d.dim_names) + ") differ from " +
                        paths.front().string() + " (" + join(demos.front().dim_names) + ")");
    }
    demos.push_back(std::move(d));
  }
  return demos;
}

std::string formatTrajectoryCsv(const Vector& t, const Matrix& position,
                                const std::vector<std::string>& names, const Matrix* velocity) {
  std::string out = "t";
  for (const auto& n : names) out += "," + n;
  if (velocity != nullptr) {
    for (const auto& n : names) out += ",d" + n;
  }
  out += "\n";
  for (Eigen::Index k = 0; k < t.size(); ++k) {
    out += fmt(t(k));
    for (Eigen::Index d = 0; d < position.rows(); ++d) out += "," + fmt(position(d, k));
    if (velocity != nullptr) {
      for (Eigen::Index d = 0; d < velocity->rows(); ++d) out += "," + fmt((*velocity)(d, k));
    }
    out += "\n";
  }
  return out;
}

void writeFileAtomically(const std::filesystem::path& path, const std::string& contents,
                         const std::function<void()>& before_rename) {
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
  std::string tmpl = (dir / ("." + path.filename().string() + ".tmp-XXXXXX")).string();
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0) {
    throw ConfigError(path.string() + ": cannot create a temporary file in " + dir.string() +
                      " (" + std::strerror(errno) + ")");
  }
  const std::string tmp = tmpl;
  auto fail = [&](const std::string& what) {
    const int err = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    throw ConfigError(path.string() + ": " + what + " (" + std::strerror(err) + ")");
  };
  size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + written, contents.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write failed");
    }
    written += static_cast<size_t>(n);
  }
  if (::fchmod(fd, 0644) != 0) fail("chmod failed");
  if (::fsync(fd) != 0) fail("fsync failed");
  if (::close(fd) != 0) {
    ::unlink(tmp.c_str());
    throw ConfigError(path.string() + ": close failed");
  }
  if (before_rename) before_rename();
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw ConfigError(path.string() + ": rename failed (" + std::strerror(err) + ")");
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace kitt::learner
