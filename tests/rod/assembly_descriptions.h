// Rod and junction descriptions the assembly tests build their trees and loops from.
#pragma once

#include "rod/rod_model.h"

namespace rod {

/// A straight rod of `num_segments` segments and the description's default material.
inline RodDescription Straight(int num_segments, double length, Vector3 origin,
                               Vector3 direction, FixedEnds fixed) {
  RodDescription rod;
  rod.num_segments = num_segments;
  rod.length = length;
  rod.origin = origin;
  rod.direction = direction;
  rod.fixed = fixed;
  return rod;
}

/// Joins the end of rod_a's last segment to the start of rod_b's segment segment_b.
inline JunctionDescription EndToStart(int rod_a, int rod_b, JunctionType type,
                                      int segment_b = 0) {
  JunctionDescription junction;
  junction.a = {rod_a, -1, SegmentEnd::kEnd};
  junction.b = {rod_b, segment_b, SegmentEnd::kStart};
  junction.type = type;
  return junction;
}

}  // namespace rod
