// Random rod assemblies for the learned warm start: trees drawn from ranges of the tree
// generator's keys (depth, branching, branch angle, taper, stiffness, discretisation), so that
// training and held-out scenes differ (rodsim generate --scenario tree, rodsim evaluate --study
// assemblies). The generators live in rod/scene, above the data library, hence here.
#pragma once

#include <random>
#include <string>
#include <vector>

#include "rod/assembly_generators.h"
#include "rod/rod_dataset.h"

namespace rodsim {

/// The ranges trees are drawn from (uniform unless said otherwise). The size is bounded so that
/// a data set trains in minutes on two cores: depth 2..4 with two children per rod (7..31 rods),
/// depth 2..3 with three (13..40 rods), 4..10 segments per rod: 28..400 segments.
struct TreeRanges {
  int min_depth = 2, max_depth = 4;         ///< with branching 2; at most 3 with branching 3
  int min_branching = 2, max_branching = 3;
  double min_angle_deg = 15, max_angle_deg = 50;
  double min_length = 0.6, max_length = 1.4;             ///< m, the stem
  double min_radius = 0.03, max_radius = 0.07;           ///< m, the stem
  double min_length_ratio = 0.6, max_length_ratio = 0.85;
  double min_radius_ratio = 0.6, max_radius_ratio = 0.8;
  double min_log10_young_modulus = 5, max_log10_young_modulus = 7.5;  ///< E = 10^U Pa
  int min_segments = 4, max_segments = 10;               ///< per rod
  /// One line for data set metadata.
  std::string Describe() const;
};

/// One tree drawn from `ranges`; its junctions are elastic (the shipped tree's).
rod::TreeOptions SampleTree(const TreeRanges& ranges, std::mt19937& random);

/// The sampler rodsim generate --scenario tree gives rod::GenerateDataset.
rod::AssemblySampler TreeSampler(const TreeRanges& ranges = {});

}  // namespace rodsim
