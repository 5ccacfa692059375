// Tree and net generators: rods and junctions from a few keys (see the header).
#include "rod/assembly_generators.h"

#include <cmath>
#include <numbers>

#include "warmstart/enum_names.h"

namespace rod {
namespace {

// Two unit vectors perpendicular to the unit vector `axis` and to each other.
void Perpendiculars(const Vector3& axis, Vector3* e1, Vector3* e2) {
  const Vector3 helper = std::abs(axis.x()) < 0.9 ? Vector3::UnitX() : Vector3::UnitZ();
  *e1 = axis.cross(helper).normalized();
  *e2 = axis.cross(*e1);
}

}  // namespace

const warmstart::OptionSchema<TreeOptions>& TreeSchema() {
  using warmstart::NumberRange;
  using Tree = TreeOptions;
  static const warmstart::OptionSchema<Tree> schema = [] {
    warmstart::OptionSchema<Tree> s;
    s.Integer("depth", 0, 12, [](Tree& t) -> int& { return t.depth; }, "levels of branching");
    s.Integer("branching", 1, 8, [](Tree& t) -> int& { return t.branching; }, "children per rod");
    s.Number("branch_angle_deg", NumberRange::Closed(0, 90), "degrees",
             [](Tree& t) -> double& { return t.branch_angle_deg; },
             "tilt of a child from its parent");
    s.Number("length", NumberRange::Positive(), "m", [](Tree& t) -> double& { return t.length; },
             "the stem's length");
    s.Number("radius", NumberRange::Positive(), "m", [](Tree& t) -> double& { return t.radius; },
             "the stem's radius");
    s.Number("length_ratio", NumberRange::OpenClosed(0, 1), "",
             [](Tree& t) -> double& { return t.length_ratio; }, "length of a level / its parent's");
    s.Number("radius_ratio", NumberRange::OpenClosed(0, 1), "",
             [](Tree& t) -> double& { return t.radius_ratio; }, "radius of a level / its parent's");
    s.Integer("segments", 1, 100'000, [](Tree& t) -> int& { return t.segments; },
              "segments per rod");
    s.Number("density", NumberRange::Positive(), "kg/m^3",
             [](Tree& t) -> double& { return t.density; });
    s.Number("young_modulus", NumberRange::Positive(), "Pa",
             [](Tree& t) -> double& { return t.young_modulus; }, "rods and elastic junctions");
    s.Vector3("origin", "m", [](Tree& t) -> Vector3& { return t.origin; }, "the stem's base");
    s.Vector3("direction", "", [](Tree& t) -> Vector3& { return t.direction; },
              "the stem's direction (not zero)");
    s.Choice<JunctionType>("junction", AllJunctionTypes(), JunctionTypeToString,
                           [](Tree& t) -> JunctionType& { return t.junction; },
                           "the junctions between a rod and its children");
    return s;
  }();
  return schema;
}

bool TreeOptions::IsValid(std::string* error) const {
  if (!TreeSchema().Validate(*this, "tree.", error)) return false;
  if (direction.norm() < 1e-12) {
    if (error != nullptr) {
      *error = warmstart::OutOfRangeMessage("tree.direction", "[0, 0, 0]", "a non-zero vector");
    }
    return false;
  }
  return true;
}

const char* NetPinningToString(NetPinning pinning) {
  switch (pinning) {
    case NetPinning::kNone: return "none";
    case NetPinning::kCorners: return "corners";
    case NetPinning::kEdges: return "edges";
  }
  return "unknown";
}

const std::vector<NetPinning>& AllNetPinnings() {
  static const std::vector<NetPinning> pinnings = {NetPinning::kCorners, NetPinning::kEdges,
                                                   NetPinning::kNone};
  return pinnings;
}

const warmstart::OptionSchema<NetOptions>& NetSchema() {
  using warmstart::NumberRange;
  using Net = NetOptions;
  static const warmstart::OptionSchema<Net> schema = [] {
    warmstart::OptionSchema<Net> s;
    s.Integer("rows", 2, 1000, [](Net& n) -> int& { return n.rows; }, "rods along x");
    s.Integer("columns", 2, 1000, [](Net& n) -> int& { return n.columns; }, "rods along z");
    s.Number("spacing", NumberRange::Positive(), "m", [](Net& n) -> double& { return n.spacing; },
             "between neighbouring parallel rods");
    s.Integer("segments_per_cell", 1, 100, [](Net& n) -> int& { return n.segments_per_cell; });
    s.Number("radius", NumberRange::Positive(), "m", [](Net& n) -> double& { return n.radius; });
    s.Number("density", NumberRange::Positive(), "kg/m^3",
             [](Net& n) -> double& { return n.density; });
    s.Number("young_modulus", NumberRange::Positive(), "Pa",
             [](Net& n) -> double& { return n.young_modulus; }, "rods and elastic junctions");
    s.Number("stretch_compliance", NumberRange::NonNegative(), "m/N",
             [](Net& n) -> double& { return n.stretch_compliance; },
             "XPBD compliance of the rods' zero-stretch rows");
    s.Vector3("origin", "m", [](Net& n) -> Vector3& { return n.origin; },
              "the corner of row 0 and column 0");
    s.Choice<NetPinning>("pinned", AllNetPinnings(), NetPinningToString,
                         [](Net& n) -> NetPinning& { return n.pinned; },
                         "which segments are fixed");
    s.Choice<JunctionType>("junction", AllJunctionTypes(), JunctionTypeToString,
                           [](Net& n) -> JunctionType& { return n.junction; },
                           "the junctions at the crossings");
    return s;
  }();
  return schema;
}

bool NetOptions::IsValid(std::string* error) const {
  return NetSchema().Validate(*this, "net.", error);
}

void GenerateTree(const TreeOptions& options, std::vector<RodDescription>* rods,
                  std::vector<JunctionDescription>* junctions) {
  struct Pending {
    int parent = -1;  // rod index, -1 for the stem
    int level = 0;
    Vector3 origin, direction;
  };
  const double tilt = options.branch_angle_deg * std::numbers::pi / 180.0;
  const double golden_angle = std::numbers::pi * (3.0 - std::sqrt(5.0));
  std::vector<Pending> queue = {{-1, 0, options.origin, options.direction.normalized()}};
  for (size_t next = 0; next < queue.size(); ++next) {
    const Pending pending = queue[next];
    RodDescription rod;
    rod.num_segments = options.segments;
    rod.length = options.length * std::pow(options.length_ratio, pending.level);
    rod.radius = options.radius * std::pow(options.radius_ratio, pending.level);
    rod.density = options.density;
    rod.young_modulus = options.young_modulus;
    rod.origin = pending.origin;
    rod.direction = pending.direction;
    rod.fixed = pending.parent < 0 ? FixedEnds::kFirst : FixedEnds::kNone;
    const int index = static_cast<int>(rods->size());
    rods->push_back(rod);
    if (pending.parent >= 0) {
      JunctionDescription junction;
      junction.a = {pending.parent, -1, SegmentEnd::kEnd};
      junction.b = {index, 0, SegmentEnd::kStart};
      junction.type = options.junction;
      junction.young_modulus = options.young_modulus;
      junctions->push_back(junction);
    }
    if (pending.level == options.depth) continue;
    Vector3 e1, e2;
    Perpendiculars(pending.direction, &e1, &e2);
    const Vector3 tip = pending.origin + rod.length * pending.direction;
    for (int c = 0; c < options.branching; ++c) {
      const double azimuth =
          2.0 * std::numbers::pi * c / options.branching + golden_angle * pending.level;
      const Vector3 side = std::cos(azimuth) * e1 + std::sin(azimuth) * e2;
      const Vector3 direction =
          (std::cos(tilt) * pending.direction + std::sin(tilt) * side).normalized();
      queue.push_back({index, pending.level + 1, tip, direction});
    }
  }
}

void GenerateNet(const NetOptions& options, std::vector<RodDescription>* rods,
                 std::vector<JunctionDescription>* junctions) {
  const int first_rod = static_cast<int>(rods->size());
  const int k = options.segments_per_cell;
  auto make_rod = [&](Vector3 origin, Vector3 direction, int num_cells, bool pin_both) {
    RodDescription rod;
    rod.num_segments = num_cells * k;
    rod.length = num_cells * options.spacing;
    rod.radius = options.radius;
    rod.density = options.density;
    rod.young_modulus = options.young_modulus;
    rod.stretch_compliance = options.stretch_compliance;
    rod.origin = origin;
    rod.direction = direction;
    rod.fixed = pin_both ? FixedEnds::kBoth : FixedEnds::kNone;
    rods->push_back(rod);
  };
  // Rows along x (index r, at z = r spacing), then columns along z (index c, at x = c spacing).
  for (int r = 0; r < options.rows; ++r) {
    const bool edge_row = r == 0 || r == options.rows - 1;
    const bool pin = options.pinned == NetPinning::kEdges ||
                     (options.pinned == NetPinning::kCorners && edge_row);
    make_rod(options.origin + Vector3(0, 0, r * options.spacing), Vector3::UnitX(),
             options.columns - 1, pin);
  }
  for (int c = 0; c < options.columns; ++c) {
    make_rod(options.origin + Vector3(c * options.spacing, 0, 0), Vector3::UnitZ(),
             options.rows - 1, options.pinned == NetPinning::kEdges);
  }
  // The crossing of row r and column c is centreline point c k of the row and r k of the column:
  // the start of that segment, or the end of the last one at the far end.
  auto side = [&](int rod, int point, int num_segments) {
    JunctionSide s;
    s.rod = rod;
    s.segment = point < num_segments ? point : num_segments - 1;
    s.end = point < num_segments ? SegmentEnd::kStart : SegmentEnd::kEnd;
    return s;
  };
  for (int r = 0; r < options.rows; ++r) {
    for (int c = 0; c < options.columns; ++c) {
      JunctionDescription junction;
      junction.a = side(first_rod + r, c * k, (options.columns - 1) * k);
      junction.b = side(first_rod + options.rows + c, r * k, (options.rows - 1) * k);
      junction.type = options.junction;
      junction.young_modulus = options.young_modulus;
      junctions->push_back(junction);
    }
  }
}

}  // namespace rod
