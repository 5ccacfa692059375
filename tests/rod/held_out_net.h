// The held-out net of the assembly-learning tests, shared by the tests that replay the shipped
// net model on it.
#pragma once

#include <numbers>

#include "rod/assembly_generators.h"

namespace rod {

/// 6 x 5 rods, 3 segments per cell, corners pinned (147 segments): keys inside the training
/// ranges (apps/rodsim/assembly_samples.h, NetRanges) that no training draw has exactly.
inline NetOptions HeldOutNetOptions() {
  NetOptions net;
  net.rows = 6;
  net.columns = 5;
  net.spacing = 0.1;
  net.segments_per_cell = 3;
  net.radius = 0.01;
  net.young_modulus = 3e6;
  net.pinned = NetPinning::kCorners;
  net.stretch_compliance = (net.spacing / net.segments_per_cell) /
                           (net.young_modulus * std::numbers::pi * net.radius * net.radius);
  return net;
}

}  // namespace rod
