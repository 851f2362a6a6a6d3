#pragma once
/// @file
/// Counts heap allocations made by the current thread, through a replacement of the global
/// operator new/delete linked into every test binary. Use it to prove that a real-time step does
/// not allocate:
///
///   kitt::test::AllocationCounter counter;
///   step(...);
///   EXPECT_EQ(counter.allocations(), 0);

#include <cstdint>

namespace kitt::test {

/// Allocations by this thread since construction (operator new of any form; malloc is not
/// counted, so this is a lower bound for C code).
class AllocationCounter {
 public:
  AllocationCounter();
  int64_t allocations() const;

 private:
  int64_t start_;
};

/// Total allocations made by this thread so far.
int64_t threadAllocations();

}  // namespace kitt::test
