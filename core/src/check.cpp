#include "kitt/core/check.hpp"

#include <cstdio>
#include <cstdlib>

namespace kitt::core::detail {

void demandFailed(const char* condition, const char* file, int line) noexcept {
  std::fprintf(stderr, "kitt: invariant violated: %s (%s:%d)\n", condition, file, line);
  std::abort();
}

}  // namespace kitt::core::detail
