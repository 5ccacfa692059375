// The immutable description of a mass-spring system: particles (mass, initial position, pinned
// or free), Hookean springs between them (stiffness, rest length), gravity and mass-proportional
// damping; with builders for the two shipped shapes, a hanging chain and a cloth patch.
//
// Design note. This is the "model" of the model/state split (docs/architecture.md): built once
// and checked at the boundary (Build reports the first bad field by name, value and allowed range
// and leaves the output untouched), then only read by the step. Pinned particles are fixed in
// space: they are not unknowns of the step's system (see spring_system.h), so the model numbers
// the free particles 0..num_free_particles()-1 in particle order (free_index).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace springs {

using Vector3 = Eigen::Vector3d;
using Matrix3 = Eigen::Matrix3d;

struct Particle {
  Vector3 position = Vector3::Zero();  ///< Initial position, m (world).
  double mass = 1e-2;                  ///< kg, > 0.
  bool pinned = false;                 ///< Fixed in space for the whole simulation.
};

/// A linear (Hookean) spring: force k (|x_b - x_a| - l0) along the spring.
struct Spring {
  int a = 0;                  ///< Particle index.
  int b = 1;                  ///< Particle index, != a.
  double stiffness = 100;     ///< k, N/m, > 0.
  double rest_length = 0.1;   ///< l0, m, > 0.
};

struct SpringModelDescription {
  std::vector<Particle> particles;
  std::vector<Spring> springs;
  Vector3 gravity = Vector3(0, -9.81, 0);  ///< m/s^2.
  /// c, 1/s, >= 0: the force -c m v on every free particle (mass-proportional Rayleigh damping).
  /// It changes how fast a system comes to rest, not where.
  double mass_damping = 0;
};

class SpringModel {
 public:
  /// Checks `description` and builds the model into *model. On failure returns false with
  /// "<key>: value <v> is out of range (<range>)" (e.g. "springs[3].stiffness: value -1 is out of
  /// range (> 0 N/m)") in *error and leaves *model untouched.
  static bool Build(const SpringModelDescription& description, SpringModel* model,
                    std::string* error);

  int num_particles() const { return static_cast<int>(particles_.size()); }
  int num_springs() const { return static_cast<int>(springs_.size()); }
  int num_free_particles() const { return static_cast<int>(free_particles_.size()); }
  const std::vector<Particle>& particles() const { return particles_; }
  const std::vector<Spring>& springs() const { return springs_; }
  const Vector3& gravity() const { return gravity_; }
  double mass_damping() const { return mass_damping_; }
  /// The free number (0..num_free_particles()-1) of particle `particle`, or -1 if it is pinned.
  int free_index(int particle) const { return free_index_[particle]; }
  /// The particle index of free particle `free` (ascending).
  const std::vector<int>& free_particles() const { return free_particles_; }

 private:
  std::vector<Particle> particles_;
  std::vector<Spring> springs_;
  Vector3 gravity_ = Vector3::Zero();
  double mass_damping_ = 0;
  std::vector<int> free_index_;
  std::vector<int> free_particles_;
};

/// A chain (rope) of springs from particle 0, which is pinned, along `direction`.
struct ChainOptions {
  int num_particles = 20;          ///< >= 2 (the pinned one included).
  double length = 2.0;             ///< m, > 0: rest length of the whole chain.
  double particle_mass = 1e-2;     ///< kg, > 0, every particle.
  double stiffness = 100;          ///< N/m, > 0, every spring.
  /// From the pinned particle towards the free end; normalised; must not be zero.
  Vector3 direction = Vector3(0, -1, 0);
  bool pin_first = true;           ///< false: every particle free.
  Vector3 gravity = Vector3(0, -9.81, 0);  ///< m/s^2.
  double mass_damping = 0;         ///< 1/s, >= 0 (SpringModelDescription::mass_damping).
};

/// Which particles of a cloth are pinned.
enum class ClothPins {
  kNone,
  kTwoCorners,  ///< The two corners of row 0: (0, 0) and (0, num_columns - 1).
  kFirstRow,    ///< Every particle of row 0.
};

/// A rectangular cloth patch in the horizontal x-z plane (y = 0): particle (row r, column c) at
/// (c * width / (num_columns - 1), 0, r * depth / (num_rows - 1)), index r * num_columns + c.
/// Structural springs join grid neighbours, shear springs the diagonals of every cell, bending
/// springs every second particle along rows and columns (only with bending_stiffness > 0).
struct ClothOptions {
  int num_rows = 10;               ///< >= 2.
  int num_columns = 10;            ///< >= 2.
  double width = 1.0;              ///< m, > 0, along x (columns).
  double depth = 1.0;              ///< m, > 0, along z (rows).
  double particle_mass = 1e-2;     ///< kg, > 0, every particle.
  double structural_stiffness = 1e3;  ///< N/m, > 0.
  double shear_stiffness = 1e2;       ///< N/m, >= 0 (0: no shear springs).
  double bending_stiffness = 0;       ///< N/m, >= 0 (0: no bending springs).
  ClothPins pins = ClothPins::kTwoCorners;
  Vector3 gravity = Vector3(0, -9.81, 0);  ///< m/s^2.
  double mass_damping = 0;         ///< 1/s, >= 0.
};

/// The description of a chain or cloth; false with "chain.<key>: ..." / "cloth.<key>: ..." in
/// *error (and *description untouched) for invalid options.
bool MakeChainDescription(const ChainOptions& options, SpringModelDescription* description,
                          std::string* error);
bool MakeClothDescription(const ClothOptions& options, SpringModelDescription* description,
                          std::string* error);

/// The index of cloth particle (row, column).
inline int ClothParticle(const ClothOptions& options, int row, int column) {
  return row * options.num_columns + column;
}

}  // namespace springs
