#include "kitt/core/data_dir.hpp"

#include <cstdlib>
#include <system_error>

#include "kitt/core/check.hpp"

namespace kitt::core {

namespace fs = std::filesystem;

fs::path executableDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path(".") : exe.parent_path();
}

fs::path dataDir() {
  const char* env = std::getenv("KITT_DATA_DIR");
  if (env != nullptr && *env != '\0') {
    std::error_code ec;
    if (!fs::is_directory(env, ec)) {
      throw ConfigError(std::string("KITT_DATA_DIR='") + env + "' is not a directory");
    }
    return fs::path(env);
  }
  const fs::path beside = executableDir() / ".." / "share" / "kitt";
  std::error_code ec;
  if (fs::is_directory(beside, ec)) return beside.lexically_normal();
  return {};
}

std::string resolveDataPath(const std::string& path) {
  std::error_code ec;
  const fs::path p(path);
  if (path.empty() || p.is_absolute() || fs::exists(p, ec)) return path;
  const fs::path dir = dataDir();
  if (dir.empty()) return path;
  const fs::path in_data = dir / p;
  return fs::exists(in_data, ec) ? in_data.string() : path;
}

}  // namespace kitt::core
