// The paper's scenarios and their Table-1 sampling (see paper_scenarios.h).
#include "rod/paper_scenarios.h"

#include <cmath>

namespace rod {

RodDescription PaperBendingRod() {
  RodDescription rod;
  rod.shape = RodShape::kStraight;
  rod.num_segments = 30;
  rod.length = 4.0;
  rod.radius = 0.05;
  rod.density = 1000;
  rod.young_modulus = 1e5;
  rod.angle_deg = 0;
  rod.fixed = FixedEnds::kFirst;
  return rod;
}

RodDescription PaperHelix() {
  RodDescription rod;
  rod.shape = RodShape::kHelix;
  rod.num_segments = 60;
  rod.radius = 0.05;
  rod.density = 1000;
  rod.torsion_modulus = 1e5;
  rod.young_modulus = 2.6e5;  // E = 2 (1 + nu) G with nu = 0.3
  rod.helix_radius = 0.5;
  rod.helix_height = 0.5;
  rod.windings = 2.5;
  rod.fixed = FixedEnds::kFirst;
  return rod;
}

RodDescription SampleBendingRod(const BendingRodRanges& ranges, std::mt19937& random) {
  RodDescription rod = PaperBendingRod();
  rod.num_segments =
      std::uniform_int_distribution<int>(ranges.min_segments, ranges.max_segments)(random);
  rod.young_modulus = std::pow(
      10.0, std::uniform_real_distribution<double>(ranges.min_log10_young, ranges.max_log10_young)(random));
  rod.torsion_modulus = -1;
  rod.angle_deg =
      std::uniform_real_distribution<double>(ranges.min_angle_deg, ranges.max_angle_deg)(random);
  rod.length = std::uniform_real_distribution<double>(ranges.min_length, ranges.max_length)(random);
  return rod;
}

RodDescription SampleHelix(const HelixRanges& ranges, std::mt19937& random) {
  RodDescription rod = PaperHelix();
  rod.num_segments =
      std::uniform_int_distribution<int>(ranges.min_segments, ranges.max_segments)(random);
  rod.torsion_modulus = std::pow(
      10.0, std::uniform_real_distribution<double>(ranges.min_log10_torsion, ranges.max_log10_torsion)(random));
  rod.young_modulus = 2.6 * rod.torsion_modulus;
  rod.helix_radius = std::uniform_real_distribution<double>(ranges.min_radius, ranges.max_radius)(random);
  rod.helix_height = std::uniform_real_distribution<double>(ranges.min_height, ranges.max_height)(random);
  rod.windings = std::uniform_real_distribution<double>(ranges.min_windings, ranges.max_windings)(random);
  return rod;
}

}  // namespace rod
