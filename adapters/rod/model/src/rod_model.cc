// Builds the rod model: segment geometry and inertia, fixed flags, joints with rest Darboux
// vectors, clamp handling and compliances (docs/rod_simulator.md).
#include "rod/rod_model.h"

#include "warmstart/enum_names.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

namespace rod {
namespace {

constexpr double kDefaultPoissonRatio = 0.3;  // G = E / (2 (1 + nu)) when no G is given.
constexpr int kMaxNumSegments = 10'000'000;

bool Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

// The centreline points P_0..P_N of one rod (N + 1 points, segment i from P_i to P_i+1).
std::vector<Vector3> Centreline(const RodDescription& rod) {
  const int n = rod.num_segments;
  std::vector<Vector3> points(n + 1);
  const Vector3 axis = rod.direction.normalized();
  if (rod.shape == RodShape::kStraight) {
    Vector3 tangent = axis;
    const Vector3 side = axis.cross(Vector3::UnitY());
    if (side.norm() > 1e-12 && rod.angle_deg != 0.0) {
      const double angle = rod.angle_deg * std::numbers::pi / 180.0;
      tangent = Eigen::AngleAxisd(angle, side.normalized()) * axis;
    }
    for (int k = 0; k <= n; ++k) {
      points[k] = rod.origin + (rod.length * k / n) * tangent;
    }
    return points;
  }
  Vector3 up = Vector3::UnitY();
  if (std::abs(axis.dot(up)) > 0.9) up = Vector3::UnitZ();
  const Vector3 e1 = (up - up.dot(axis) * axis).normalized();
  const Vector3 e2 = axis.cross(e1);
  const double total_angle = 2.0 * std::numbers::pi * rod.windings;
  for (int k = 0; k <= n; ++k) {
    const double s = static_cast<double>(k) / n;
    const double theta = total_angle * s;
    points[k] = rod.origin + rod.helix_radius * ((std::cos(theta) - 1.0) * e1 +
                                                 std::sin(theta) * e2) +
                rod.helix_height * s * axis;
  }
  return points;
}

// The rest relative rotation (w >= 0) and Darboux vector of a joint between segments a and b.
void SetRestRotation(const RestPose& pose, Joint* joint) {
  const Quaternion& qa = pose.orientations[joint->a];
  const Quaternion& qb = pose.orientations[joint->b];
  joint->rest_relative_rotation = (qa.conjugate() * qb).normalized();
  if (joint->rest_relative_rotation.w() < 0) joint->rest_relative_rotation.coeffs() *= -1.0;
  joint->rest_darboux = (2.0 / joint->average_length) * joint->rest_relative_rotation.vec();
}

// Bend-twist compliances 1 / (K lbar), K = (E I, E I, G J) with I of the average radius.
void SetBendTwistCompliance(double young_modulus, double torsion_modulus, double average_radius,
                            Joint* joint) {
  const double area_moment = std::numbers::pi * std::pow(average_radius, 4) / 4.0;
  const double bending = young_modulus * area_moment;
  const double twisting = torsion_modulus * 2.0 * area_moment;
  joint->compliance[3] = 1.0 / (bending * joint->average_length);
  joint->compliance[4] = 1.0 / (bending * joint->average_length);
  joint->compliance[5] = 1.0 / (twisting * joint->average_length);
  joint->young_modulus = young_modulus;
  joint->torsion_modulus = torsion_modulus;
}

double TorsionModulusOr(double torsion_modulus, double young_modulus) {
  return torsion_modulus > 0 ? torsion_modulus
                             : young_modulus / (2.0 * (1.0 + kDefaultPoissonRatio));
}

// The segment index of a junction side inside the model arrays.
int SegmentOf(const std::vector<RodRange>& ranges, const JunctionSide& side) {
  const RodRange& range = ranges[side.rod];
  const int local = side.segment < 0 ? side.segment + range.num_segments : side.segment;
  return range.first_segment + local;
}

// RodModel::AssemblyOf for every rod: the connected components of the rods under the junctions
// (union-find), numbered in the order of their first rod.
std::vector<int> RodAssemblies(int num_rods, const std::vector<JunctionDescription>& junctions) {
  std::vector<int> parent(num_rods);
  for (int r = 0; r < num_rods; ++r) parent[r] = r;
  auto root = [&](int r) {
    while (parent[r] != r) r = parent[r] = parent[parent[r]];
    return r;
  };
  for (const JunctionDescription& junction : junctions) {
    const int a = root(junction.a.rod), b = root(junction.b.rod);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
  std::vector<int> assembly(num_rods, -1), number(num_rods, -1);
  int num_assemblies = 0;
  for (int r = 0; r < num_rods; ++r) {
    int& n = number[root(r)];
    if (n < 0) n = num_assemblies++;
    assembly[r] = n;
  }
  return assembly;
}

}  // namespace

const char* SegmentEndToString(SegmentEnd end) {
  return end == SegmentEnd::kStart ? "start" : "end";
}

const char* JunctionTypeToString(JunctionType type) {
  return type == JunctionType::kRigid ? "rigid" : "elastic";
}

const std::vector<SegmentEnd>& AllSegmentEnds() {
  static const std::vector<SegmentEnd> ends = {SegmentEnd::kStart, SegmentEnd::kEnd};
  return ends;
}

const std::vector<JunctionType>& AllJunctionTypes() {
  static const std::vector<JunctionType> types = {JunctionType::kRigid, JunctionType::kElastic};
  return types;
}

const warmstart::OptionSchema<JunctionDescription>& JunctionSchema() {
  using warmstart::NumberRange;
  using Junction = JunctionDescription;
  static const warmstart::OptionSchema<Junction> schema = [] {
    auto elastic = [](const Junction& j) { return j.type == JunctionType::kElastic; };
    warmstart::OptionSchema<Junction> s;
    s.Choice<JunctionType>("type", AllJunctionTypes(), JunctionTypeToString,
                           [](Junction& j) -> JunctionType& { return j.type; },
                           "rigid (the rest relative orientation held exactly) or elastic");
    s.Number("young_modulus", NumberRange::Positive(), "Pa",
             [](Junction& j) -> double& { return j.young_modulus; },
             "bending stiffness E I of the junction")
        .When(elastic, "type elastic");
    s.Number("torsion_modulus", NumberRange::Positive(), "Pa",
             [](Junction& j) -> double& { return j.torsion_modulus; },
             "twisting stiffness G J (default E / (2 (1 + 0.3)))")
        .When([](const Junction& j) { return j.type == JunctionType::kElastic &&
                                             j.torsion_modulus != -1; },
              "type elastic and a given torsion modulus");
    return s;
  }();
  return schema;
}

bool ValidateJunctions(const std::vector<RodDescription>& rods,
                       const std::vector<JunctionDescription>& junctions, std::string* error) {
  for (size_t j = 0; j < junctions.size(); ++j) {
    const JunctionDescription& junction = junctions[j];
    const std::string where = "connections[" + std::to_string(j) + "]";
    for (const auto& [name, side] : {std::pair<const char*, const JunctionSide&>("a", junction.a),
                                     std::pair<const char*, const JunctionSide&>("b", junction.b)}) {
      const std::string key = where + "." + name;
      if (side.rod < 0 || side.rod >= static_cast<int>(rods.size())) {
        return Fail(error, warmstart::OutOfRangeMessage(
                               key + ".rod", std::to_string(side.rod),
                               "[0, " + std::to_string(rods.size()) + "), a rod index"));
      }
      const int n = rods[side.rod].num_segments;
      if (side.segment < -n || side.segment >= n) {
        return Fail(error, warmstart::OutOfRangeMessage(
                               key + ".segment", std::to_string(side.segment),
                               "[-" + std::to_string(n) + ", " + std::to_string(n) +
                                   "), a segment of rod " + std::to_string(side.rod)));
      }
    }
    auto local = [&](const JunctionSide& side) {
      const int n = rods[side.rod].num_segments;
      return side.segment < 0 ? side.segment + n : side.segment;
    };
    if (junction.a.rod == junction.b.rod && local(junction.a) == local(junction.b)) {
      return Fail(error, warmstart::OutOfRangeMessage(
                             where + ".b.segment", std::to_string(junction.b.segment),
                             "a segment other than " + where + ".a's (a junction joins two "
                             "segments)"));
    }
    if (!JunctionSchema().Validate(junction, where + ".", error)) return false;
  }
  return true;
}

const char* RodShapeToString(RodShape shape) {
  return shape == RodShape::kStraight ? "straight" : "helix";
}

const char* FixedEndsToString(FixedEnds fixed) {
  switch (fixed) {
    case FixedEnds::kNone: return "none";
    case FixedEnds::kFirst: return "first";
    case FixedEnds::kLast: return "last";
    case FixedEnds::kBoth: return "both";
  }
  return "unknown";
}

const std::vector<RodShape>& AllRodShapes() {
  static const std::vector<RodShape> shapes = {RodShape::kStraight, RodShape::kHelix};
  return shapes;
}

const std::vector<FixedEnds>& AllFixedEnds() {
  static const std::vector<FixedEnds> ends = {FixedEnds::kFirst, FixedEnds::kLast,
                                              FixedEnds::kBoth, FixedEnds::kNone};
  return ends;
}

bool ParseRodShape(const std::string& name, RodShape* shape) {
  return warmstart::ParseEnumName(name, {RodShape::kStraight, RodShape::kHelix}, RodShapeToString,
                                  shape);
}

bool ParseFixedEnds(const std::string& name, FixedEnds* fixed) {
  return warmstart::ParseEnumName(
      name, {FixedEnds::kNone, FixedEnds::kFirst, FixedEnds::kLast, FixedEnds::kBoth},
      FixedEndsToString, fixed);
}

const warmstart::OptionSchema<RodDescription>& RodDescriptionSchema() {
  using warmstart::NumberRange;
  using Rod = RodDescription;
  static const warmstart::OptionSchema<Rod> schema = [] {
    auto straight = [](const Rod& r) { return r.shape == RodShape::kStraight; };
    auto helix = [](const Rod& r) { return r.shape == RodShape::kHelix; };
    warmstart::OptionSchema<Rod> s;
    s.Choice<RodShape>("shape", AllRodShapes(), RodShapeToString,
                       [](Rod& r) -> RodShape& { return r.shape; },
                       "straight (the paper's bending rod) or helix");
    s.Integer("segments", 1, kMaxNumSegments, [](Rod& r) -> int& { return r.num_segments; },
              "rigid segments N");
    s.Number("length", NumberRange::Positive(), "m", [](Rod& r) -> double& { return r.length; },
             "total length L (all segments, the fixed one included)")
        .When(straight, "shape straight");
    s.Number("radius", NumberRange::Positive(), "m", [](Rod& r) -> double& { return r.radius; });
    s.Number("density", NumberRange::Positive(), "kg/m^3",
             [](Rod& r) -> double& { return r.density; });
    s.Number("young_modulus", NumberRange::Positive(), "Pa",
             [](Rod& r) -> double& { return r.young_modulus; });
    s.Number("torsion_modulus", NumberRange::Positive(), "Pa",
             [](Rod& r) -> double& { return r.torsion_modulus; },
             "shear modulus G (default E / (2 (1 + 0.3)))")
        .When([](const Rod& r) { return r.torsion_modulus != -1; }, "a given torsion modulus");
    s.Vector3("origin", "m", [](Rod& r) -> Vector3& { return r.origin; },
              "the start of the centreline");
    s.Vector3("direction", "", [](Rod& r) -> Vector3& { return r.direction; },
              "straight: the tangent before tilting; helix: the axis (normalised, not zero)");
    s.Number("angle_deg", NumberRange::Closed(-90, 90), "degrees",
             [](Rod& r) -> double& { return r.angle_deg; },
             "tilt of the tangent towards +y (the paper's phi0)")
        .When(straight, "shape straight");
    s.Choice<FixedEnds>("fixed", AllFixedEnds(), FixedEndsToString,
                        [](Rod& r) -> FixedEnds& { return r.fixed; },
                        "which end segments are fixed");
    s.Vector3("velocity", "m/s", [](Rod& r) -> Vector3& { return r.velocity; },
              "initial velocity of every free segment");
    s.Number("stretch_compliance", NumberRange::NonNegative(), "m/N",
             [](Rod& r) -> double& { return r.stretch_compliance; },
             "XPBD compliance of the zero-stretch rows");
    s.Number("helix_radius", NumberRange::Positive(), "m",
             [](Rod& r) -> double& { return r.helix_radius; })
        .When(helix, "shape helix");
    s.Number("helix_height", NumberRange::NonNegative(), "m",
             [](Rod& r) -> double& { return r.helix_height; }, "total rise along the axis")
        .When(helix, "shape helix");
    s.Number("windings", NumberRange::Positive(), "", [](Rod& r) -> double& { return r.windings; },
             "number of turns")
        .When(helix, "shape helix");
    return s;
  }();
  return schema;
}

bool RodDescription::IsValid(std::string* error) const {
  if (!RodDescriptionSchema().Validate(*this, "", error)) return false;
  if (direction.norm() < 1e-12) {
    return Fail(error, "direction: value [0, 0, 0] is out of range (a non-zero vector)");
  }
  return true;
}

const warmstart::OptionSchema<SceneEffects>& GravitySchema() {
  static const warmstart::OptionSchema<SceneEffects> schema = [] {
    warmstart::OptionSchema<SceneEffects> s;
    s.Vector3("gravity", "m/s^2", [](SceneEffects& e) -> Vector3& { return e.gravity; },
              "the effect runs when it is not zero");
    return s;
  }();
  return schema;
}

const warmstart::OptionSchema<SceneEffects>& DampingSchema() {
  using warmstart::NumberRange;
  static const warmstart::OptionSchema<SceneEffects> schema = [] {
    warmstart::OptionSchema<SceneEffects> s;
    s.Number("linear", NumberRange::NonNegative(), "1/s",
             [](SceneEffects& e) -> double& { return e.linear_damping; },
             "v *= max(0, 1 - h c) after each step");
    s.Number("angular", NumberRange::NonNegative(), "1/s",
             [](SceneEffects& e) -> double& { return e.angular_damping; });
    return s;
  }();
  return schema;
}

const warmstart::OptionSchema<ExternalForce>& ExternalForceSchema() {
  static const warmstart::OptionSchema<ExternalForce> schema = [] {
    warmstart::OptionSchema<ExternalForce> s;
    s.Vector3("force", "N", [](ExternalForce& f) -> Vector3& { return f.force; }, "world frame");
    s.Vector3("torque", "N m", [](ExternalForce& f) -> Vector3& { return f.torque; },
              "world frame");
    return s;
  }();
  return schema;
}

bool SceneEffects::IsValid(const std::vector<RodDescription>& rods, std::string* error) const {
  if (!GravitySchema().Validate(*this, "", error) ||
      !DampingSchema().Validate(*this, "damping.", error)) {
    return false;
  }
  for (size_t f = 0; f < external_forces.size(); ++f) {
    const ExternalForce& force = external_forces[f];
    const std::string where = "external_forces[" + std::to_string(f) + "]";
    if (force.rod < 0 || force.rod >= static_cast<int>(rods.size())) {
      return Fail(error, warmstart::OutOfRangeMessage(
                             where + ".rod", std::to_string(force.rod),
                             "[0, " + std::to_string(rods.size()) + "), a rod index"));
    }
    const int n = rods[force.rod].num_segments;
    if (force.segment < -n || force.segment >= n) {
      return Fail(error, warmstart::OutOfRangeMessage(
                             where + ".segment", std::to_string(force.segment),
                             "[-" + std::to_string(n) + ", " + std::to_string(n) +
                                 "), a segment of rod " + std::to_string(force.rod)));
    }
    if (!ExternalForceSchema().Validate(force, where + ".", error)) return false;
  }
  return true;
}

bool RodModel::Build(const std::vector<RodDescription>& rods, const SceneEffects& effects,
                     RodModel* model, std::string* error) {
  return Build(rods, {}, effects, model, error);
}

bool RodModel::Build(const std::vector<RodDescription>& rods,
                     const std::vector<JunctionDescription>& junctions, const SceneEffects& effects,
                     RodModel* model, std::string* error) {
  for (size_t r = 0; r < rods.size(); ++r) {
    std::string message;
    if (!rods[r].IsValid(&message)) return Fail(error, "rods[" + std::to_string(r) + "]." + message);
  }
  if (!effects.IsValid(rods, error)) return false;
  if (!ValidateJunctions(rods, junctions, error)) return false;

  RodModel built;
  built.descriptions_ = rods;
  built.junctions_ = junctions;
  built.rod_assemblies_ = RodAssemblies(static_cast<int>(rods.size()), junctions);
  built.effects_ = effects;
  for (size_t r = 0; r < rods.size(); ++r) {
    const RodDescription& rod = rods[r];
    const int n = rod.num_segments;
    const std::vector<Vector3> points = Centreline(rod);
    RodRange range;
    range.first_segment = built.num_segments();
    range.num_segments = n;
    range.first_joint = built.num_joints();
    range.radius = rod.radius;
    const double torsion_modulus = TorsionModulusOr(rod.torsion_modulus, rod.young_modulus);
    Quaternion previous_orientation = Quaternion::Identity();
    Vector3 previous_tangent = Vector3::UnitZ();
    for (int i = 0; i < n; ++i) {
      const Vector3 chord = points[i + 1] - points[i];
      Segment segment;
      segment.length = chord.norm();
      segment.radius = rod.radius;
      segment.density = rod.density;
      segment.rod = static_cast<int>(r);
      segment.fixed = (i == 0 && (rod.fixed == FixedEnds::kFirst || rod.fixed == FixedEnds::kBoth)) ||
                      (i == n - 1 && (rod.fixed == FixedEnds::kLast || rod.fixed == FixedEnds::kBoth));
      segment.mass = std::numbers::pi * rod.radius * rod.radius * segment.length * rod.density;
      const double transverse =
          segment.mass * (3.0 * rod.radius * rod.radius + segment.length * segment.length) / 12.0;
      segment.inertia = Vector3(transverse, transverse, segment.mass * rod.radius * rod.radius / 2.0);
      if (!segment.fixed) {
        segment.inverse_mass = 1.0 / segment.mass;
        segment.inverse_inertia = segment.inertia.cwiseInverse();
      }
      range.rest_length += segment.length;
      // Minimal rotation from the previous segment's frame (parallel transport), so that a helix
      // starts with the smallest possible rest twist.
      const Vector3 tangent = chord / segment.length;
      Quaternion orientation = Quaternion::FromTwoVectors(previous_tangent, tangent) *
                               previous_orientation;
      orientation.normalize();
      previous_orientation = orientation;
      previous_tangent = tangent;
      built.segments_.push_back(segment);
      built.rest_pose_.positions.push_back(0.5 * (points[i] + points[i + 1]));
      built.rest_pose_.orientations.push_back(orientation);
      built.rest_pose_.velocities.push_back(segment.fixed ? Vector3::Zero() : rod.velocity);
    }
    for (int i = 0; i + 1 < n; ++i) {
      const int a = range.first_segment + i;
      const int b = a + 1;
      const Segment& sa = built.segments_[a];
      const Segment& sb = built.segments_[b];
      if (sa.fixed && sb.fixed) continue;
      Joint joint;
      joint.a = a;
      joint.b = b;
      joint.rod = static_cast<int>(r);
      joint.clamp = sa.fixed || sb.fixed;
      joint.joint_point_a = Vector3(0, 0, 0.5 * sa.length);
      joint.joint_point_b = Vector3(0, 0, -0.5 * sb.length);
      joint.average_length = 0.5 * (sa.length + sb.length) * (joint.clamp ? 0.5 : 1.0);
      SetRestRotation(built.rest_pose_, &joint);
      joint.compliance.head<3>().setConstant(rod.stretch_compliance);
      SetBendTwistCompliance(rod.young_modulus, torsion_modulus, 0.5 * (sa.radius + sb.radius),
                             &joint);
      built.joints_.push_back(joint);
    }
    range.num_joints = built.num_joints() - range.first_joint;
    built.rods_.push_back(range);
  }
  // Junctions: the joint point is the midpoint of the two chosen ends at rest, expressed in each
  // body frame, so that C_s = 0 and C_bt = 0 at rest whatever the geometry.
  for (size_t j = 0; j < junctions.size(); ++j) {
    const JunctionDescription& junction = junctions[j];
    Joint joint;
    joint.a = SegmentOf(built.rods_, junction.a);
    joint.b = SegmentOf(built.rods_, junction.b);
    const Segment& sa = built.segments_[joint.a];
    const Segment& sb = built.segments_[joint.b];
    if (sa.fixed && sb.fixed) continue;
    joint.rod = junction.a.rod;
    joint.junction = static_cast<int>(j);
    joint.clamp = sa.fixed || sb.fixed;
    const RestPose& pose = built.rest_pose_;
    auto end_point = [&](int s, const Segment& segment, SegmentEnd end) {
      const double sign = end == SegmentEnd::kEnd ? 0.5 : -0.5;
      return Vector3(pose.positions[s] + pose.orientations[s] * Vector3(0, 0, sign * segment.length));
    };
    const Vector3 point = 0.5 * (end_point(joint.a, sa, junction.a.end) +
                                 end_point(joint.b, sb, junction.b.end));
    joint.joint_point_a = pose.orientations[joint.a].conjugate() * (point - pose.positions[joint.a]);
    joint.joint_point_b = pose.orientations[joint.b].conjugate() * (point - pose.positions[joint.b]);
    joint.average_length = 0.5 * (sa.length + sb.length) * (joint.clamp ? 0.5 : 1.0);
    SetRestRotation(pose, &joint);
    joint.compliance.head<3>().setConstant(rods[junction.a.rod].stretch_compliance);
    if (junction.type == JunctionType::kElastic) {
      SetBendTwistCompliance(junction.young_modulus,
                             TorsionModulusOr(junction.torsion_modulus, junction.young_modulus),
                             0.5 * (sa.radius + sb.radius), &joint);
    }
    built.joints_.push_back(joint);
    ++built.num_junction_joints_;
  }
  *model = std::move(built);
  return true;
}

std::vector<std::string> RodModel::EffectNames() const {
  std::vector<std::string> names;
  if (effects_.gravity.squaredNorm() > 0) names.push_back("gravity");
  if (effects_.linear_damping > 0 || effects_.angular_damping > 0) names.push_back("damping");
  if (!effects_.external_forces.empty()) names.push_back("external_forces");
  return names;
}

}  // namespace rod
