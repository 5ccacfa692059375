// Builds the rod model: segment geometry and inertia, fixed flags, joints with rest Darboux
// vectors, clamp handling and compliances (docs/rod_simulator.md).
#include "rod/rod_model.h"

#include "warmstart/enum_names.h"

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

std::string Describe(const char* field, double value, const char* range) {
  std::ostringstream out;
  out << field << " = " << value << " is out of range (" << range << ")";
  return out.str();
}

bool IsFiniteVector(const Vector3& v) { return v.allFinite(); }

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

}  // namespace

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

bool ParseRodShape(const std::string& name, RodShape* shape) {
  return warmstart::ParseEnumName(name, {RodShape::kStraight, RodShape::kHelix}, RodShapeToString,
                                  shape);
}

bool ParseFixedEnds(const std::string& name, FixedEnds* fixed) {
  return warmstart::ParseEnumName(
      name, {FixedEnds::kNone, FixedEnds::kFirst, FixedEnds::kLast, FixedEnds::kBoth},
      FixedEndsToString, fixed);
}

bool RodDescription::IsValid(std::string* error) const {
  if (num_segments < 1 || num_segments > kMaxNumSegments) {
    return Fail(error, Describe("segments", num_segments, ">= 1 and <= 1e7"));
  }
  if (!(radius > 0) || !std::isfinite(radius)) return Fail(error, Describe("radius", radius, "> 0 m"));
  if (!(density > 0) || !std::isfinite(density)) {
    return Fail(error, Describe("density", density, "> 0 kg/m^3"));
  }
  if (!(young_modulus > 0) || !std::isfinite(young_modulus)) {
    return Fail(error, Describe("young_modulus", young_modulus, "> 0 Pa"));
  }
  if (torsion_modulus != -1 && (!(torsion_modulus > 0) || !std::isfinite(torsion_modulus))) {
    return Fail(error, Describe("torsion_modulus", torsion_modulus, "> 0 Pa"));
  }
  if (!IsFiniteVector(origin)) return Fail(error, "origin is not finite");
  if (!IsFiniteVector(direction) || direction.norm() < 1e-12) {
    return Fail(error, "direction must be a finite non-zero vector");
  }
  if (!IsFiniteVector(velocity)) return Fail(error, "velocity is not finite");
  if (!std::isfinite(angle_deg)) return Fail(error, Describe("angle_deg", angle_deg, "finite"));
  if (!(stretch_compliance >= 0) || !std::isfinite(stretch_compliance)) {
    return Fail(error, Describe("stretch_compliance", stretch_compliance, ">= 0 m/N"));
  }
  if (shape == RodShape::kStraight) {
    if (!(length > 0) || !std::isfinite(length)) return Fail(error, Describe("length", length, "> 0 m"));
  } else {
    if (!(helix_radius > 0) || !std::isfinite(helix_radius)) {
      return Fail(error, Describe("helix_radius", helix_radius, "> 0 m"));
    }
    if (!(helix_height >= 0) || !std::isfinite(helix_height)) {
      return Fail(error, Describe("helix_height", helix_height, ">= 0 m"));
    }
    if (!(windings > 0) || !std::isfinite(windings)) {
      return Fail(error, Describe("windings", windings, "> 0"));
    }
  }
  return true;
}

bool RodModel::Build(const std::vector<RodDescription>& rods, const SceneEffects& effects,
                     RodModel* model, std::string* error) {
  for (size_t r = 0; r < rods.size(); ++r) {
    std::string message;
    if (!rods[r].IsValid(&message)) return Fail(error, "rods[" + std::to_string(r) + "]." + message);
  }
  if (!effects.gravity.allFinite()) return Fail(error, "gravity is not finite");
  if (!(effects.linear_damping >= 0) || !std::isfinite(effects.linear_damping)) {
    return Fail(error, Describe("damping.linear", effects.linear_damping, ">= 0 1/s"));
  }
  if (!(effects.angular_damping >= 0) || !std::isfinite(effects.angular_damping)) {
    return Fail(error, Describe("damping.angular", effects.angular_damping, ">= 0 1/s"));
  }
  for (size_t f = 0; f < effects.external_forces.size(); ++f) {
    const ExternalForce& force = effects.external_forces[f];
    const std::string where = "external_forces[" + std::to_string(f) + "]";
    if (force.rod < 0 || force.rod >= static_cast<int>(rods.size())) {
      return Fail(error, where + ".rod = " + std::to_string(force.rod) + " is out of range ([0, " +
                             std::to_string(rods.size()) + "))");
    }
    const int n = rods[force.rod].num_segments;
    if (force.segment < -n || force.segment >= n) {
      return Fail(error, where + ".segment = " + std::to_string(force.segment) +
                             " is out of range ([-" + std::to_string(n) + ", " +
                             std::to_string(n) + "))");
    }
    if (!force.force.allFinite() || !force.torque.allFinite()) {
      return Fail(error, where + " is not finite");
    }
  }

  RodModel built;
  built.descriptions_ = rods;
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
    const double torsion_modulus = rod.torsion_modulus > 0
                                       ? rod.torsion_modulus
                                       : rod.young_modulus / (2.0 * (1.0 + kDefaultPoissonRatio));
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
      const Quaternion& qa = built.rest_pose_.orientations[a];
      const Quaternion& qb = built.rest_pose_.orientations[b];
      joint.rest_relative_rotation = (qa.conjugate() * qb).normalized();
      if (joint.rest_relative_rotation.w() < 0) {
        joint.rest_relative_rotation.coeffs() *= -1.0;
      }
      joint.rest_darboux = (2.0 / joint.average_length) * joint.rest_relative_rotation.vec();
      const double average_radius = 0.5 * (sa.radius + sb.radius);
      const double area_moment = std::numbers::pi * std::pow(average_radius, 4) / 4.0;
      const double bending = rod.young_modulus * area_moment;
      const double twisting = torsion_modulus * 2.0 * area_moment;
      joint.compliance.head<3>().setConstant(rod.stretch_compliance);
      joint.compliance[3] = 1.0 / (bending * joint.average_length);
      joint.compliance[4] = 1.0 / (bending * joint.average_length);
      joint.compliance[5] = 1.0 / (twisting * joint.average_length);
      joint.young_modulus = rod.young_modulus;
      joint.torsion_modulus = torsion_modulus;
      built.joints_.push_back(joint);
    }
    range.num_joints = built.num_joints() - range.first_joint;
    built.rods_.push_back(range);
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
