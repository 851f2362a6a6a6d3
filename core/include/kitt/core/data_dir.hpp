#pragma once
/// @file
/// Where the executables find kitt's data: the robot configurations and URDFs (robots/), the
/// scenarios (scenarios/) and kitt-console's bundled page (console/). No executable carries a
/// path of the source tree; the data directory is found from where the executable is:
///
/// - installed (`cmake --install build --prefix P`): P/bin/kitt-* and P/share/kitt/;
/// - in a build tree: build/bin/kitt-* (and the tests in build/tests/) and build/share/kitt/,
///   which the configure step makes with links to the source tree's robots/ and scenarios/ and
///   to the console's bundle in the build tree.
///
/// None of these functions is real-time safe (file system calls); they run at start-up.

#include <filesystem>
#include <string>

namespace kitt::core {

/// The directory of the running executable (/proc/self/exe), or "." when it cannot be read.
std::filesystem::path executableDir();

/// The data directory: $KITT_DATA_DIR when set and not empty, else executableDir()/../share/kitt
/// when that exists, else an empty path.
/// @throws ConfigError when KITT_DATA_DIR is set but is not a directory (naming its value).
std::filesystem::path dataDir();

/// A file argument of an executable: @p path unchanged when it is empty, absolute or exists
/// relative to the working directory; else dataDir() / @p path when that exists; else @p path
/// unchanged (so that the error of whoever opens it names the path the user gave).
std::string resolveDataPath(const std::string& path);

}  // namespace kitt::core
