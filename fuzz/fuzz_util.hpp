#pragma once
/// @file
/// Shared helpers of kitt's libFuzzer targets: an always-on check that aborts with a message
/// (libFuzzer then saves the input as a crash artifact), paths of the source tree, and a scratch
/// file for readers that take a path.
///
/// Not RT-safe; test code only.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#ifndef KITT_SOURCE_DIR
#error "KITT_SOURCE_DIR must name the source tree (fuzz/CMakeLists.txt defines it)"
#endif

namespace kitt::fuzz {

/// Aborts with @p what when @p ok is false: an invariant of the code under test is broken.
inline void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "kitt fuzz invariant broken: %s\n", what);
    std::abort();
  }
}

/// Aborts: the code under test threw something its contract does not allow.
[[noreturn]] inline void unexpected(const char* where, const char* what) {
  std::fprintf(stderr, "kitt fuzz: unexpected exception in %s: %s\n", where, what);
  std::abort();
}

/// A finding that fuzz/README.md lists as open (not yet fixed in the code under test): skipped so
/// that the target keeps exploring, unless KITT_FUZZ_STRICT=1 (then it aborts, to reproduce it).
inline void knownFinding(const char* id, const char* what) {
  const char* strict = std::getenv("KITT_FUZZ_STRICT");
  if (strict != nullptr && strict[0] == '1') {
    std::fprintf(stderr, "kitt fuzz: open finding %s: %s\n", id, what);
    std::abort();
  }
}

/// Path of a file in the source tree (compile-time KITT_SOURCE_DIR).
inline std::string sourcePath(const std::string& relative) {
  return std::string(KITT_SOURCE_DIR) + "/" + relative;
}

/// A per-process scratch file (in TMPDIR or /tmp) that each input is written to.
class ScratchFile {
 public:
  explicit ScratchFile(const char* suffix) {
    // /dev/shm when there is one (no disk I/O per input), else TMPDIR or /tmp.
    const char* dir = std::getenv("TMPDIR");
    std::string base = dir != nullptr && *dir != '\0' ? dir : "/tmp";
    if (::access("/dev/shm", W_OK) == 0) base = "/dev/shm";
    path_ = base + "/kitt-fuzz-" + std::to_string(::getpid()) + suffix;
  }
  ~ScratchFile() { std::remove(path_.c_str()); }
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;

  /// Replaces the file's contents with @p size bytes of @p data; returns its path.
  const std::string& write(const uint8_t* data, size_t size) {
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    check(f != nullptr, "cannot create the scratch file");
    const size_t written = size == 0 ? 0 : std::fwrite(data, 1, size, f);
    check(written == size && std::fclose(f) == 0, "cannot write the scratch file");
    return path_;
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace kitt::fuzz
