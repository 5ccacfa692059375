// Random trees from ranges of the tree generator's keys (see the header).
#include "assembly_samples.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace rodsim {

std::string TreeRanges::Describe() const {
  char text[512];
  std::snprintf(text, sizeof(text),
                "tree: depth %d..%d (at most 3 with branching 3), branching %d..%d, branch angle "
                "U(%g,%g) deg, stem length U(%g,%g) m, radius U(%g,%g) m, length ratio U(%g,%g), "
                "radius ratio U(%g,%g), E = 10^U(%g,%g) Pa, %d..%d segments per rod, elastic "
                "junctions, rho 1000 kg/m^3, pinned base",
                min_depth, max_depth, min_branching, max_branching, min_angle_deg, max_angle_deg,
                min_length, max_length, min_radius, max_radius, min_length_ratio, max_length_ratio,
                min_radius_ratio, max_radius_ratio, min_log10_young_modulus,
                max_log10_young_modulus, min_segments, max_segments);
  return text;
}

rod::TreeOptions SampleTree(const TreeRanges& ranges, std::mt19937& random) {
  auto uniform = [&](double low, double high) {
    return std::uniform_real_distribution<double>(low, high)(random);
  };
  auto integer = [&](int low, int high) { return std::uniform_int_distribution<int>(low, high)(random); };
  rod::TreeOptions tree;
  tree.branching = integer(ranges.min_branching, ranges.max_branching);
  tree.depth = integer(ranges.min_depth, tree.branching >= 3 ? std::min(3, ranges.max_depth)
                                                             : ranges.max_depth);
  tree.branch_angle_deg = uniform(ranges.min_angle_deg, ranges.max_angle_deg);
  tree.length = uniform(ranges.min_length, ranges.max_length);
  tree.radius = uniform(ranges.min_radius, ranges.max_radius);
  tree.length_ratio = uniform(ranges.min_length_ratio, ranges.max_length_ratio);
  tree.radius_ratio = uniform(ranges.min_radius_ratio, ranges.max_radius_ratio);
  tree.young_modulus =
      std::pow(10.0, uniform(ranges.min_log10_young_modulus, ranges.max_log10_young_modulus));
  tree.segments = integer(ranges.min_segments, ranges.max_segments);
  tree.density = 1000;
  tree.junction = rod::JunctionType::kElastic;
  return tree;
}

rod::AssemblySampler TreeSampler(const TreeRanges& ranges) {
  return [ranges](std::mt19937& random, std::vector<rod::RodDescription>* rods,
                  std::vector<rod::JunctionDescription>* junctions, std::string* error) {
    const rod::TreeOptions tree = SampleTree(ranges, random);
    if (!tree.IsValid(error)) return false;
    rods->clear();
    junctions->clear();
    rod::GenerateTree(tree, rods, junctions);
    return true;
  };
}

}  // namespace rodsim
