// Building and checking mass-spring models, and the chain and cloth builders (see
// spring_model.h).
#include "springs/spring_model.h"

#include <cmath>
#include <sstream>

namespace springs {
namespace {

bool Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

// "<key>: value <v> is out of range (<range>)", the message shape of every springs check.
template <typename T>
bool OutOfRange(std::string* error, const std::string& key, const T& value, const char* range) {
  std::ostringstream out;
  out << key << ": value " << value << " is out of range (" << range << ")";
  return Fail(error, out.str());
}

bool IsPositive(double value) { return value > 0 && std::isfinite(value); }
bool IsNonNegative(double value) { return value >= 0 && std::isfinite(value); }

std::string VectorText(const Vector3& v) {
  std::ostringstream out;
  out << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return out.str();
}

}  // namespace

bool SpringModel::Build(const SpringModelDescription& description, SpringModel* model,
                        std::string* error) {
  const int num_particles = static_cast<int>(description.particles.size());
  for (int i = 0; i < num_particles; ++i) {
    const Particle& particle = description.particles[i];
    const std::string key = "particles[" + std::to_string(i) + "]";
    if (!IsPositive(particle.mass)) return OutOfRange(error, key + ".mass", particle.mass, "> 0 kg");
    if (!particle.position.allFinite()) {
      return OutOfRange(error, key + ".position", VectorText(particle.position), "finite, m");
    }
  }
  for (int s = 0; s < static_cast<int>(description.springs.size()); ++s) {
    const Spring& spring = description.springs[s];
    const std::string key = "springs[" + std::to_string(s) + "]";
    const std::string index_range = "[0, " + std::to_string(num_particles - 1) + "]";
    if (spring.a < 0 || spring.a >= num_particles) {
      return OutOfRange(error, key + ".a", spring.a, index_range.c_str());
    }
    if (spring.b < 0 || spring.b >= num_particles) {
      return OutOfRange(error, key + ".b", spring.b, index_range.c_str());
    }
    if (spring.b == spring.a) {
      return OutOfRange(error, key + ".b", spring.b, ("!= a = " + std::to_string(spring.a)).c_str());
    }
    if (!IsPositive(spring.stiffness)) {
      return OutOfRange(error, key + ".stiffness", spring.stiffness, "> 0 N/m");
    }
    if (!IsPositive(spring.rest_length)) {
      return OutOfRange(error, key + ".rest_length", spring.rest_length, "> 0 m");
    }
  }
  if (!description.gravity.allFinite()) {
    return OutOfRange(error, "gravity", VectorText(description.gravity), "finite, m/s^2");
  }
  if (!IsNonNegative(description.mass_damping)) {
    return OutOfRange(error, "mass_damping", description.mass_damping, ">= 0 1/s");
  }
  SpringModel built;
  built.particles_ = description.particles;
  built.springs_ = description.springs;
  built.gravity_ = description.gravity;
  built.mass_damping_ = description.mass_damping;
  built.free_index_.assign(num_particles, -1);
  for (int i = 0; i < num_particles; ++i) {
    if (description.particles[i].pinned) continue;
    built.free_index_[i] = static_cast<int>(built.free_particles_.size());
    built.free_particles_.push_back(i);
  }
  *model = std::move(built);
  return true;
}

bool MakeChainDescription(const ChainOptions& options, SpringModelDescription* description,
                          std::string* error) {
  if (options.num_particles < 2) {
    return OutOfRange(error, "chain.num_particles", options.num_particles, ">= 2");
  }
  if (!IsPositive(options.length)) return OutOfRange(error, "chain.length", options.length, "> 0 m");
  if (!IsPositive(options.particle_mass)) {
    return OutOfRange(error, "chain.particle_mass", options.particle_mass, "> 0 kg");
  }
  if (!IsPositive(options.stiffness)) {
    return OutOfRange(error, "chain.stiffness", options.stiffness, "> 0 N/m");
  }
  if (!options.direction.allFinite() || !(options.direction.norm() > 0)) {
    return OutOfRange(error, "chain.direction", VectorText(options.direction),
                      "finite and not zero");
  }
  if (!options.gravity.allFinite()) {
    return OutOfRange(error, "chain.gravity", VectorText(options.gravity), "finite, m/s^2");
  }
  if (!IsNonNegative(options.mass_damping)) {
    return OutOfRange(error, "chain.mass_damping", options.mass_damping, ">= 0 1/s");
  }
  SpringModelDescription chain;
  const int n = options.num_particles;
  const double rest_length = options.length / (n - 1);
  const Vector3 direction = options.direction.normalized();
  for (int i = 0; i < n; ++i) {
    Particle particle;
    particle.position = (i * rest_length) * direction;
    particle.mass = options.particle_mass;
    particle.pinned = options.pin_first && i == 0;
    chain.particles.push_back(particle);
  }
  for (int i = 0; i + 1 < n; ++i) chain.springs.push_back({i, i + 1, options.stiffness, rest_length});
  chain.gravity = options.gravity;
  chain.mass_damping = options.mass_damping;
  *description = std::move(chain);
  return true;
}

bool MakeClothDescription(const ClothOptions& options, SpringModelDescription* description,
                          std::string* error) {
  if (options.num_rows < 2) return OutOfRange(error, "cloth.num_rows", options.num_rows, ">= 2");
  if (options.num_columns < 2) {
    return OutOfRange(error, "cloth.num_columns", options.num_columns, ">= 2");
  }
  if (!IsPositive(options.width)) return OutOfRange(error, "cloth.width", options.width, "> 0 m");
  if (!IsPositive(options.depth)) return OutOfRange(error, "cloth.depth", options.depth, "> 0 m");
  if (!IsPositive(options.particle_mass)) {
    return OutOfRange(error, "cloth.particle_mass", options.particle_mass, "> 0 kg");
  }
  if (!IsPositive(options.structural_stiffness)) {
    return OutOfRange(error, "cloth.structural_stiffness", options.structural_stiffness,
                      "> 0 N/m");
  }
  if (!IsNonNegative(options.shear_stiffness)) {
    return OutOfRange(error, "cloth.shear_stiffness", options.shear_stiffness, ">= 0 N/m");
  }
  if (!IsNonNegative(options.bending_stiffness)) {
    return OutOfRange(error, "cloth.bending_stiffness", options.bending_stiffness, ">= 0 N/m");
  }
  if (!options.gravity.allFinite()) {
    return OutOfRange(error, "cloth.gravity", VectorText(options.gravity), "finite, m/s^2");
  }
  if (!IsNonNegative(options.mass_damping)) {
    return OutOfRange(error, "cloth.mass_damping", options.mass_damping, ">= 0 1/s");
  }
  SpringModelDescription cloth;
  const int rows = options.num_rows, columns = options.num_columns;
  const double dx = options.width / (columns - 1);
  const double dz = options.depth / (rows - 1);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) {
      Particle particle;
      particle.position = Vector3(c * dx, 0, r * dz);
      particle.mass = options.particle_mass;
      particle.pinned =
          (options.pins == ClothPins::kFirstRow && r == 0) ||
          (options.pins == ClothPins::kTwoCorners && r == 0 && (c == 0 || c == columns - 1));
      cloth.particles.push_back(particle);
    }
  }
  // Rest lengths from the initial positions, so the cloth starts unstressed.
  auto add = [&](int r0, int c0, int r1, int c1, double stiffness) {
    const int a = ClothParticle(options, r0, c0), b = ClothParticle(options, r1, c1);
    const double length = (cloth.particles[b].position - cloth.particles[a].position).norm();
    cloth.springs.push_back({a, b, stiffness, length});
  };
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) {
      if (c + 1 < columns) add(r, c, r, c + 1, options.structural_stiffness);
      if (r + 1 < rows) add(r, c, r + 1, c, options.structural_stiffness);
      if (options.shear_stiffness > 0 && r + 1 < rows && c + 1 < columns) {
        add(r, c, r + 1, c + 1, options.shear_stiffness);
        add(r, c + 1, r + 1, c, options.shear_stiffness);
      }
      if (options.bending_stiffness > 0) {
        if (c + 2 < columns) add(r, c, r, c + 2, options.bending_stiffness);
        if (r + 2 < rows) add(r, c, r + 2, c, options.bending_stiffness);
      }
    }
  }
  cloth.gravity = options.gravity;
  cloth.mass_damping = options.mass_damping;
  *description = std::move(cloth);
  return true;
}

}  // namespace springs
