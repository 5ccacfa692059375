// Generators of rod assemblies from a few scene keys: a tree (a pinned stem that branches level
// after level, lengths and radii tapering) and a net (rows x columns of straight rods joined at
// their crossings, corners or edges pinned). Each returns rod descriptions and the junctions
// between them (docs/assemblies.md, docs/scenes.md "tree", "net").
#pragma once

#include <string>
#include <vector>

#include "rod/rod_model.h"
#include "warmstart/option_schema.h"

namespace rod {

/// The scene object "tree". The stem starts at `origin` along `direction`, its first segment
/// fixed (the base pinned); every rod of level l < depth carries `branching` children from its
/// end, tilted by branch_angle_deg from it and spread evenly around it (a rotated start per level
/// so the crown is not planar). Level l has length * length_ratio^l and radius * radius_ratio^l.
struct TreeOptions {
  int depth = 3;                  ///< Levels of branching, [0, 12]: 1 + b + ... + b^depth rods.
  int branching = 2;              ///< Children per rod, [1, 8].
  double branch_angle_deg = 30;   ///< degrees, [0, 90].
  double length = 1.0;            ///< m, > 0, the stem.
  double radius = 0.05;           ///< m, > 0, the stem.
  double length_ratio = 0.7;      ///< (0, 1], per level.
  double radius_ratio = 0.7;      ///< (0, 1], per level.
  int segments = 16;              ///< [1, 1e5] per rod.
  double density = 1000;          ///< kg/m^3, > 0.
  double young_modulus = 1e6;     ///< Pa, > 0 (rods and elastic junctions).
  Vector3 origin = Vector3::Zero();     ///< m.
  Vector3 direction = Vector3::UnitY();  ///< The stem's direction, non-zero.
  JunctionType junction = JunctionType::kElastic;  ///< Between a rod and its children.
  bool IsValid(std::string* error) const;  ///< TreeSchema().Validate, prefix "tree.".
};

const warmstart::OptionSchema<TreeOptions>& TreeSchema();

enum class NetPinning { kNone, kCorners, kEdges };
const char* NetPinningToString(NetPinning pinning);
const std::vector<NetPinning>& AllNetPinnings();

/// The scene object "net": `rows` rods along +x and `columns` rods along +z in the horizontal
/// plane y = origin.y, `spacing` apart, each cell `segments_per_cell` segments long, joined at
/// every crossing (a shared centreline point of both rods) by a junction.
struct NetOptions {
  int rows = 10;                 ///< Rods along x, [2, 1000].
  int columns = 10;              ///< Rods along z, [2, 1000].
  double spacing = 0.1;          ///< m, > 0, between neighbouring parallel rods.
  int segments_per_cell = 4;     ///< [1, 100].
  double radius = 0.01;          ///< m, > 0.
  double density = 1000;         ///< kg/m^3, > 0.
  double young_modulus = 1e6;    ///< Pa, > 0 (rods and elastic junctions).
  /// m/N, >= 0, of the rods' zero-stretch rows. A rod between two pinned points is taut: with the
  /// inextensible default (1e-10) a net pinned at its corners or edges can only sag by
  /// stretching, so its scenes give the rods an elastic stretch (about lbar / (E A)).
  double stretch_compliance = 1e-10;
  Vector3 origin = Vector3::Zero();  ///< m, the corner of row 0 and column 0.
  /// corners: the four corner segments fixed; edges: the end segments of every rod fixed.
  NetPinning pinned = NetPinning::kCorners;
  JunctionType junction = JunctionType::kElastic;
  bool IsValid(std::string* error) const;  ///< NetSchema().Validate, prefix "net.".
};

const warmstart::OptionSchema<NetOptions>& NetSchema();

/// Appends the tree's rods and junctions (rod indices offset by rods->size()).
void GenerateTree(const TreeOptions& options, std::vector<RodDescription>* rods,
                  std::vector<JunctionDescription>* junctions);
/// Appends the net's rods and junctions (rod indices offset by rods->size()).
void GenerateNet(const NetOptions& options, std::vector<RodDescription>* rods,
                 std::vector<JunctionDescription>* junctions);

}  // namespace rod
