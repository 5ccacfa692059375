// Random rod assemblies for the learned warm start: trees and nets drawn from ranges of the tree
// and net generators' keys (size, shape, stiffness, discretisation, pinning), so that training and
// held-out scenes differ (rodsim generate --scenario tree|net, rodsim evaluate --study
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
  double min_branch_angle_deg = 15, max_branch_angle_deg = 50;
  double min_length = 0.6, max_length = 1.4;             ///< m, the stem
  double min_radius = 0.03, max_radius = 0.07;           ///< m, the stem
  double min_length_ratio = 0.6, max_length_ratio = 0.85;
  double min_radius_ratio = 0.6, max_radius_ratio = 0.8;
  double min_log10_young_modulus = 5, max_log10_young_modulus = 7.5;  ///< E = 10^U Pa
  int min_segments = 4, max_segments = 10;               ///< per rod
  /// Every min <= its max and inside the tree generator's range of the key (TreeSchema), and
  /// min_depth <= 3 when max_branching >= 3; the message names the key ("tree ranges: ...").
  bool IsValid(std::string* error) const;
  /// One line for data set metadata.
  std::string Describe() const;
};

/// One tree drawn from `ranges`; its junctions are elastic (the shipped tree's).
rod::TreeOptions SampleTree(const TreeRanges& ranges, std::mt19937& random);

/// The sampler rodsim generate --scenario tree gives rod::GenerateDataset; it refuses invalid
/// ranges (the message of TreeRanges::IsValid) and draws nothing then.
rod::AssemblySampler TreeSampler(const TreeRanges& ranges = {});

/// The ranges nets are drawn from (uniform unless said otherwise). Nets have loops: their exact
/// targets come from the block Cholesky (the solver "direct" picks for loops). The size is bounded
/// so that a data set trains in minutes on two cores: 4..8 rods per direction, 2..4 segments per
/// cell: rows (columns - 1) + columns (rows - 1) cells, 48..448 segments.
struct NetRanges {
  int min_rows = 4, max_rows = 8;                    ///< rods along x
  int min_columns = 4, max_columns = 8;              ///< rods along z
  double min_spacing = 0.08, max_spacing = 0.15;     ///< m, between parallel rods
  int min_segments_per_cell = 2, max_segments_per_cell = 4;
  double min_radius = 0.005, max_radius = 0.015;     ///< m
  double min_log10_young_modulus = 5, max_log10_young_modulus = 7;  ///< E = 10^U Pa
  /// Drawn uniformly from these (each at most once); "none" would be a free fall.
  std::vector<rod::NetPinning> pinnings = {rod::NetPinning::kCorners, rod::NetPinning::kEdges};
  /// Every min <= its max and inside the net generator's range of the key (NetSchema), a
  /// non-empty list of distinct pinnings; the message names the key ("net ranges: rows: ...").
  bool IsValid(std::string* error) const;
  /// One line for data set metadata.
  std::string Describe() const;
};

/// One net drawn from `ranges` (which must be valid): elastic junctions, rho 1000 kg/m^3, and
/// the rods' stretch compliance lbar / (E pi r^2) (a rod between pinned points can only sag by
/// stretching; rod/assembly_generators.h), origin at zero.
rod::NetOptions SampleNet(const NetRanges& ranges, std::mt19937& random);

/// The sampler rodsim generate --scenario net gives rod::GenerateDataset; it refuses invalid
/// ranges (the message of NetRanges::IsValid) and draws nothing then.
rod::AssemblySampler NetSampler(const NetRanges& ranges = {});

/// The sampler of an assembly scenario by name (tree, net) with its default ranges, its range
/// line in `ranges`; false for another name.
bool AssemblySamplerByName(const std::string& name, rod::AssemblySampler* sampler,
                           std::string* ranges);

}  // namespace rodsim
