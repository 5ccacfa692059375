// The paper's two scenarios (an initially straight bending rod, an elastic helix): their defaults
// (supplementary Figure 8) and the sampling ranges of its Table 1, shared by scenes, data sets,
// evaluations and tests.
#pragma once

#include <random>

#include "rod/rod_model.h"

namespace rod {

/// The paper's defaults (supplementary Figure 8).
RodDescription PaperBendingRod();
RodDescription PaperHelix();

/// Table 1 of the paper: the training distributions of the two scenarios.
struct BendingRodRanges {
  int min_segments = 10, max_segments = 55;        ///< discrete uniform
  double min_log10_young = 4.0, max_log10_young = 6.0;  ///< E = 10^a Pa
  double min_angle_deg = 0.0, max_angle_deg = 45.0;
  double min_length = 1.0, max_length = 5.0;       ///< m
};
struct HelixRanges {
  int min_segments = 45, max_segments = 105;
  double min_log10_torsion = 4.0, max_log10_torsion = 6.0;  ///< G = 10^a Pa
  double min_radius = 0.4, max_radius = 0.6;       ///< helix radius, m
  double min_height = 0.4, max_height = 0.6;       ///< helix height, m
  double min_windings = 2.0, max_windings = 3.0;
};
RodDescription SampleBendingRod(const BendingRodRanges& ranges, std::mt19937& random);
RodDescription SampleHelix(const HelixRanges& ranges, std::mt19937& random);

}  // namespace rod
