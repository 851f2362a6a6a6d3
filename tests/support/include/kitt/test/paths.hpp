#pragma once
/// @file
/// Paths of the source and build trees for tests (from KITT_SOURCE_DIR / KITT_BINARY_DIR set by
/// CTest, falling back to the configure-time paths).

#include <string>

namespace kitt::test {

std::string sourceDir();
std::string binaryDir();
/// Path of a file in the source tree, e.g. sourcePath("robots/lwr4plus.urdf").
std::string sourcePath(const std::string& relative);
/// The LWR 4+ URDF shipped in robots/.
std::string lwrUrdfPath();
/// Directory of the built executables (build/bin).
std::string binDir();

}  // namespace kitt::test

/// Expects @p statement to throw an exception derived from std::exception whose what() contains
/// @p substring.
#define KITT_EXPECT_THROW_MSG(statement, substring)                                     \
  do {                                                                                 \
    try {                                                                              \
      statement;                                                                       \
      ADD_FAILURE() << "expected an exception containing '" << (substring) << "'";    \
    } catch (const std::exception& e) {                                                \
      EXPECT_NE(std::string(e.what()).find(substring), std::string::npos)              \
          << "message was: " << e.what();                                              \
    }                                                                                  \
  } while (false)
