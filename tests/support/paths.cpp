#include "kitt/test/paths.hpp"

#include <cstdlib>

namespace kitt::test {

namespace {
std::string fromEnv(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return (v != nullptr && *v != '\0') ? std::string(v) : std::string(fallback);
}
}  // namespace

std::string sourceDir() { return fromEnv("KITT_SOURCE_DIR", KITT_SOURCE_DIR_DEFAULT); }
std::string binaryDir() { return fromEnv("KITT_BINARY_DIR", KITT_BINARY_DIR_DEFAULT); }
std::string sourcePath(const std::string& relative) { return sourceDir() + "/" + relative; }
std::string lwrUrdfPath() { return sourcePath("robots/lwr4plus.urdf"); }
std::string binDir() { return binaryDir() + "/bin"; }

}  // namespace kitt::test
