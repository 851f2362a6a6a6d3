#pragma once
/// @file
/// The three error tiers of kitt.
///
/// 1. Programmer invariants: KITT_DEMAND(cond) is always on; on failure it prints the file, line
///    and condition to stderr and aborts. Never used for input validation.
/// 2. Setup-time invalid input (config, URDF, model files): throw ConfigError whose message names
///    the field, the value and the limit. Only `main` catches.
/// 3. In-loop conditions (bad message, NaN, stale input): never throw; return a status enum and
///    take the documented safe action.

#include <stdexcept>
#include <string>

namespace kitt::core {

/// A setup-time error: bad configuration, robot description or model file. The message names
/// what is wrong (file, element or field, value, limit).
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& what) : std::runtime_error(what) {}
};

namespace detail {
[[noreturn]] void demandFailed(const char* condition, const char* file, int line) noexcept;
}  // namespace detail

}  // namespace kitt::core

/// Always-on invariant check for programmer errors (not for input validation).
#define KITT_DEMAND(condition)                                                  \
  do {                                                                          \
    if (!(condition)) {                                                         \
      ::kitt::core::detail::demandFailed(#condition, __FILE__, __LINE__);       \
    }                                                                           \
  } while (false)
