// The immutable model of a scene of Cosserat rods: segments (mass, inertia, fixed flags), joints
// (rest configuration, compliance) and the scene effects. Built once from rod descriptions; the
// simulator and the kernels only read it.
//
// Design note. A rod of N segments is a chain of N rigid bodies and N-1 six-row joints. All
// segments of all rods live in one array and all joints in another, rod after rod, so that only
// consecutive joints ever share a segment: the projection matrix S is block tridiagonal with 6x6
// blocks (joints of different rods have zero coupling blocks). Conventions: the local z axis of a
// segment is the rod tangent; local x and y are the bending axes; quaternions are (w, x, y, z)
// and rotate body to world. A joint between a fixed segment and a free one is a clamp: it gets
// half the usual lbar, which places the wall at the joint point and gives second-order
// convergence of static deflections (docs/rod_simulator.md). Joints between two fixed segments do
// nothing and are omitted. Junctions (docs/assemblies.md) join segments of different rods (or
// non-consecutive ones of the same rod) with the same 6-row joint; their joints come after all
// rod joints, so a scene without junctions keeps the chain layout, and one with them makes S a
// general block-sparse matrix (a tree or a graph with loops).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "warmstart/option_schema.h"
#include "warmstart/types.h"  // the ABI guard of the installed headers

namespace rod {

using Vector3 = Eigen::Vector3d;
using Quaternion = Eigen::Quaterniond;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix3 = Eigen::Matrix3d;
using Matrix6 = Eigen::Matrix<double, 6, 6>;

enum class RodShape { kStraight, kHelix };
enum class FixedEnds { kNone, kFirst, kLast, kBoth };

const char* RodShapeToString(RodShape shape);
const char* FixedEndsToString(FixedEnds fixed);
bool ParseRodShape(const std::string& name, RodShape* shape);
bool ParseFixedEnds(const std::string& name, FixedEnds* fixed);
const std::vector<RodShape>& AllRodShapes();
const std::vector<FixedEnds>& AllFixedEnds();

/// One rod as a scene describes it. Units in the comments; defaults are the paper's Figure 8
/// bending rod (phi0 = 0, N = 30, L = 4 m, E = 1e5 Pa).
struct RodDescription {
  RodShape shape = RodShape::kStraight;
  int num_segments = 30;              ///< >= 1.
  double length = 4.0;                ///< m, > 0 (straight rods; a helix's length follows).
  double radius = 0.05;               ///< m, > 0.
  double density = 1000.0;            ///< kg/m^3, > 0.
  double young_modulus = 1e5;         ///< Pa, > 0.
  double torsion_modulus = -1;        ///< Pa, > 0; -1 means E / (2 (1 + 0.3)).
  Vector3 origin = Vector3::Zero();   ///< m, the start of the centreline.
  /// Straight: the tangent before tilting by angle_deg. Helix: the helix axis. Normalised.
  Vector3 direction = Vector3::UnitX();
  /// Straight rods: tilt in degrees of the tangent towards +y about direction x y (the paper's
  /// phi0, the angle from the horizontal).
  double angle_deg = 0.0;
  FixedEnds fixed = FixedEnds::kFirst;
  Vector3 velocity = Vector3::Zero();  ///< m/s, initial velocity of every free segment.
  double helix_radius = 0.5;   ///< m, > 0 (helix only).
  double helix_height = 0.5;   ///< m, >= 0, total rise along the axis (helix only).
  double windings = 2.5;       ///< > 0, number of turns (helix only).
  /// XPBD compliance of the zero-stretch rows in m/N (divided by h^2 in the step). The default is
  /// the tiny regularisation that makes the rod inextensible and unshearable.
  double stretch_compliance = 1e-10;
  /// RodDescriptionSchema().Validate (keys as in scene files, no prefix) and the checks that
  /// need more than one field (direction not zero).
  bool IsValid(std::string* error) const;
};

/// The declared fields of a rod (the keys of a scene's "rods" entries; the straight-only and
/// helix-only keys apply to that shape only; "torsion_modulus" only when given, -1 meaning
/// E / (2 (1 + 0.3))).
const warmstart::OptionSchema<RodDescription>& RodDescriptionSchema();

/// Which end of a segment a junction sits at (segment i runs from centreline point P_i, its
/// start, to P_i+1, its end).
enum class SegmentEnd { kStart, kEnd };
/// A rigid junction keeps the rest relative orientation exactly (bend-twist compliance 0); an
/// elastic one resists bending and twisting with its own moduli.
enum class JunctionType { kRigid, kElastic };

const char* SegmentEndToString(SegmentEnd end);
const char* JunctionTypeToString(JunctionType type);
const std::vector<SegmentEnd>& AllSegmentEnds();
const std::vector<JunctionType>& AllJunctionTypes();

/// One side of a junction: a segment of a rod and the end of it where the junction sits.
struct JunctionSide {
  int rod = 0;
  int segment = 0;  ///< Inside the rod; negative counts from the end (-1 is the last).
  SegmentEnd end = SegmentEnd::kEnd;
};

/// A Cosserat joint between two segments of any rods (a scene's "connections" entry, or made by
/// the tree and net generators). The joint point is the midpoint of the two chosen segment ends
/// at rest, the rest relative orientation and Darboux vector come from the rest pose, so a
/// junction is at rest where the rods are built.
struct JunctionDescription {
  JunctionSide a;
  JunctionSide b;
  JunctionType type = JunctionType::kRigid;
  double young_modulus = 1e5;    ///< Pa, > 0, elastic only: bending stiffness E I (I of rbar).
  double torsion_modulus = -1;   ///< Pa, > 0, elastic only; -1 means E / (2 (1 + 0.3)).
};

/// The fields of a junction other than its sides ("type", "young_modulus", "torsion_modulus").
const warmstart::OptionSchema<JunctionDescription>& JunctionSchema();

/// The junctions against `rods`: rod and segment indices that exist, two different segments,
/// the schema's fields; messages name "connections[i].a.rod", ... .
bool ValidateJunctions(const std::vector<RodDescription>& rods,
                       const std::vector<JunctionDescription>& junctions, std::string* error);

/// A point force on one segment (external force effect).
struct ExternalForce {
  int rod = 0;       ///< Index into the rods.
  int segment = 0;   ///< Index inside the rod; negative counts from the end (-1 is the last).
  Vector3 force = Vector3::Zero();   ///< N, world frame.
  Vector3 torque = Vector3::Zero();  ///< N m, world frame.
};

/// Scene-wide effects. Each runs only when the scene asks for it.
struct SceneEffects {
  Vector3 gravity = Vector3::Zero();   ///< m/s^2; the effect "gravity" runs when non-zero.
  double linear_damping = 0.0;         ///< 1/s, >= 0; v *= max(0, 1 - h c) after each step.
  double angular_damping = 0.0;        ///< 1/s, >= 0.
  std::vector<ExternalForce> external_forces;
  /// The gravity and damping fields (DampingSchema, keys under "damping."), and each force's rod
  /// and segment against `rods` (keys "external_forces[i].rod", ...).
  bool IsValid(const std::vector<RodDescription>& rods, std::string* error) const;
};

/// The scene key "gravity" (m/s^2).
const warmstart::OptionSchema<SceneEffects>& GravitySchema();
/// The keys of the scene object "damping": "linear", "angular" (1/s).
const warmstart::OptionSchema<SceneEffects>& DampingSchema();
/// The keys of an "external_forces" entry other than its rod and segment: "force" (N) and
/// "torque" (N m).
const warmstart::OptionSchema<ExternalForce>& ExternalForceSchema();

struct Segment {
  double length = 0;       ///< m
  double radius = 0;       ///< m
  double density = 0;      ///< kg/m^3
  double mass = 0;         ///< kg, pi r^2 l rho
  Vector3 inertia = Vector3::Zero();  ///< kg m^2, body frame: (transverse, transverse, axial).
  double inverse_mass = 0;            ///< 0 for fixed segments.
  Vector3 inverse_inertia = Vector3::Zero();  ///< body frame, 0 for fixed segments.
  bool fixed = false;
  int rod = 0;
};

/// One 6-row joint between segments a and b (rows 0-2 zero-stretch, rows 3-5 bend-twist).
struct Joint {
  int a = 0;
  int b = 0;
  int rod = 0;
  Vector3 joint_point_a = Vector3::Zero();  ///< c_a: the joint point in a's body frame, m.
  Vector3 joint_point_b = Vector3::Zero();  ///< c_b, m.
  /// conj(q_a) q_b at rest: the hemisphere reference for the relative rotation.
  Quaternion rest_relative_rotation = Quaternion::Identity();
  Vector3 rest_darboux = Vector3::Zero();  ///< Omega_0 = (2 / lbar) Im(rest relative), 1/m.
  double average_length = 0;  ///< lbar in m (halved for a clamp joint).
  bool clamp = false;         ///< One of a, b is fixed.
  /// Compliance alpha per row before time scaling: stretch rows m/N, bend-twist rows
  /// 1/(K lbar) in 1/(N m^3), K = (E I, E I, G J) in N m^2, matching Omega in 1/m.
  Vector6 compliance = Vector6::Zero();
  double young_modulus = 0;    ///< Pa (kept for graph encodings; 0 for a rigid junction).
  double torsion_modulus = 0;  ///< Pa.
  /// Index of the junction description this joint comes from, -1 for a joint inside a rod.
  int junction = -1;
};

/// The segments and joints of one rod inside the model arrays.
struct RodRange {
  int first_segment = 0;
  int num_segments = 0;
  int first_joint = 0;
  int num_joints = 0;
  double rest_length = 0;  ///< m, polyline length through joint points at rest.
  double radius = 0;       ///< m, of the first segment.
};

/// The rest pose of every segment (the initial state of a simulation).
struct RestPose {
  std::vector<Vector3> positions;
  std::vector<Quaternion> orientations;
  std::vector<Vector3> velocities;
};

class RodModel {
 public:
  /// Builds the model. Returns false with `error` naming the rod and field if a description is
  /// invalid; `model` is then untouched.
  static bool Build(const std::vector<RodDescription>& rods, const SceneEffects& effects,
                    RodModel* model, std::string* error);
  /// The same with junctions between rods: their joints follow the rods' joints in joints()
  /// (rod after rod, then the junctions in order; a junction between two fixed segments is
  /// omitted). Junction errors name "connections[i]...".
  static bool Build(const std::vector<RodDescription>& rods,
                    const std::vector<JunctionDescription>& junctions, const SceneEffects& effects,
                    RodModel* model, std::string* error);

  int num_segments() const { return static_cast<int>(segments_.size()); }
  int num_joints() const { return static_cast<int>(joints_.size()); }
  int num_rods() const { return static_cast<int>(rods_.size()); }
  /// Unknowns of the projection system: 6 per joint.
  int num_constraint_rows() const { return 6 * num_joints(); }

  const std::vector<Segment>& segments() const { return segments_; }
  const std::vector<Joint>& joints() const { return joints_; }
  const std::vector<RodRange>& rods() const { return rods_; }
  const std::vector<RodDescription>& descriptions() const { return descriptions_; }
  const std::vector<JunctionDescription>& junctions() const { return junctions_; }
  /// Joints that come from junctions (the last ones of joints()).
  int num_junction_joints() const { return num_junction_joints_; }
  /// The assembly rod `rod` belongs to: rods joined by junctions, directly or through other
  /// rods, share one (numbered from 0 in the order of their first rod); a rod without junctions
  /// is an assembly of its own. Contacts use it: segments of one assembly that touch at rest
  /// (a net's crossing, a branch on its parent, two branches at their common base) are held
  /// there by junctions, as a rod's own touching segments are by its joints, and are no contact
  /// pair.
  int AssemblyOf(int rod) const { return rod_assemblies_[rod]; }
  const SceneEffects& effects() const { return effects_; }
  const RestPose& rest_pose() const { return rest_pose_; }

  /// Names of the effects the scene asks for ("gravity", "damping", "external_forces").
  std::vector<std::string> EffectNames() const;

 private:
  std::vector<Segment> segments_;
  std::vector<Joint> joints_;
  std::vector<RodRange> rods_;
  std::vector<RodDescription> descriptions_;
  std::vector<JunctionDescription> junctions_;
  int num_junction_joints_ = 0;
  std::vector<int> rod_assemblies_;  // per rod: AssemblyOf
  SceneEffects effects_;
  RestPose rest_pose_;
};

}  // namespace rod
