#pragma once
// Seeded synthetic demonstrations for the learner's tests and benchmark.

#include <cstdint>
#include <vector>

#include "kitt/learner/hmm.hpp"

namespace kitt::learner::test {

// A pick-and-place motion of the flange (x, y, z in m, robot base frame) from
// [-0.55, -0.15, 0.20] to the paper's target [-0.60, 0.14, 0.027] with a lift, 10 ms samples.
// Each demonstration has its own time warp, amplitude, end offset (a few mm) and 0.5 mm noise.
// samples > 0 fixes the length; 0 gives durations 9.5..10.5 s.
std::vector<Sequence> pickPlaceDemos(int count, uint32_t seed, int samples = 0);

// A planar S-shaped curve (x, y in m) with the same kinds of variation.
std::vector<Sequence> sCurveDemos(int count, uint32_t seed, int samples = 0);

// The noise-free pick-and-place path at phase u in [0, 1].
Eigen::Vector3d pickPlaceNominal(double u);

}  // namespace kitt::learner::test
