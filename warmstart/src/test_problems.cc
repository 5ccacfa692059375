// SPD test-system generators (see test_problems.h).
#include "warmstart/test_problems.h"

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

namespace warmstart::testing {
namespace {

using Matrix3 = Eigen::Matrix3d;
using Vector3 = Eigen::Vector3d;

Matrix3 Skew(const Vector3& v) {
  Matrix3 s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

void AddBlock(int row, int col, const Eigen::Matrix<double, 6, 6>& block,
              std::vector<Eigen::Triplet<double>>* triplets) {
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) triplets->emplace_back(row + i, col + j, block(i, j));
  }
}

struct Chain {
  std::vector<Eigen::Quaterniond> orientations;
  Vector log10_moduli;
};

using Jacobian = Eigen::Matrix<double, 6, 6>;  // rows: joint; cols: (dx, dphi) of one body

// Joint j joins bodies JointBodies(o, j) = (a, b); the closing joint (j == num_joints) joins the
// last body to body 1.
std::pair<int, int> JointBodies(const RigidBodyChainOptions& o, int j) {
  if (j == o.num_joints) return {o.num_joints, 1};
  return {j / o.branching, j + 1};
}

SparseMatrix AssembleChain(const RigidBodyChainOptions& o, const Chain& chain) {
  const int num_joints = o.num_joints + (o.close_loop ? 1 : 0);
  const int num_bodies = o.num_joints + 1;
  const double l = o.link_length, r = o.radius;
  const double mass = M_PI * r * r * l * o.density;
  const Vector3 inertia(mass * (3 * r * r + l * l) / 12, mass * (3 * r * r + l * l) / 12,
                        mass * r * r / 2);
  std::vector<Eigen::Matrix<double, 6, 6>> inverse_mass(num_bodies);
  std::vector<bool> movable(num_bodies, true);
  for (int i = 0; i < num_bodies; ++i) {
    inverse_mass[i].setZero();
    if (i == 0 && o.fix_first_body) {
      movable[i] = false;
      continue;
    }
    const Matrix3 rotation = chain.orientations[i].toRotationMatrix();
    inverse_mass[i].topLeftCorner<3, 3>() = Matrix3::Identity() / mass;
    inverse_mass[i].bottomRightCorner<3, 3>() =
        rotation * inertia.cwiseInverse().asDiagonal() * rotation.transpose();
  }
  const double h2 = o.time_step * o.time_step;
  const double area_moment = M_PI * std::pow(r, 4) / 4;
  std::vector<Jacobian> ja(num_joints), jb(num_joints);
  std::vector<Eigen::Matrix<double, 6, 1>> compliance(num_joints);
  // Per body, the joints acting on it and whether as their side b.
  std::vector<std::vector<std::pair<int, bool>>> joints_of_body(num_bodies);
  for (int j = 0; j < num_joints; ++j) {
    const auto [a, b] = JointBodies(o, j);
    joints_of_body[a].push_back({j, false});
    joints_of_body[b].push_back({j, true});
    const Eigen::Quaterniond& qa = chain.orientations[a];
    const Eigen::Quaterniond& qb = chain.orientations[b];
    const Vector3 ra = qa * Vector3(0, 0, l / 2), rb = qb * Vector3(0, 0, -l / 2);
    const Eigen::Quaterniond rq = qa.conjugate() * qb;
    const Matrix3 bend = (rq.w() * Matrix3::Identity() - Skew(rq.vec())) *
                         qa.toRotationMatrix().transpose() / l;
    ja[j].setZero();
    jb[j].setZero();
    ja[j].topLeftCorner<3, 3>() = Matrix3::Identity();
    ja[j].topRightCorner<3, 3>() = -Skew(ra);
    jb[j].topLeftCorner<3, 3>() = -Matrix3::Identity();
    jb[j].topRightCorner<3, 3>() = Skew(rb);
    ja[j].bottomRightCorner<3, 3>() = -bend;
    jb[j].bottomRightCorner<3, 3>() = bend;
    // The closing joint takes the middle of the moduli's range (no draw: the tree's randomness
    // stays that of the same options without it).
    const double log10_modulus = j < o.num_joints
                                     ? chain.log10_moduli[j]
                                     : (o.min_log10_modulus + o.max_log10_modulus) / 2;
    const double young = std::pow(10.0, log10_modulus);
    const double shear = young / 2.6;  // Poisson ratio 0.3
    // The closing joint is elastic in stretch (1e-4 m/N, as the nets' rods): a loop of rigid
    // links is redundant, and J M^-1 J^T is singular in its self-stress directions, which only
    // the compliance keeps away from zero.
    compliance[j].head<3>().setConstant((j < o.num_joints ? 1e-10 : 1e-4) / h2);
    compliance[j][3] = 1.0 / (young * area_moment * l * h2);
    compliance[j][4] = compliance[j][3];
    compliance[j][5] = 1.0 / (shear * 2 * area_moment * l * h2);
  }
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(static_cast<size_t>(num_joints) * 3 * 36);
  for (int j = 0; j < num_joints; ++j) {
    const auto [a, b] = JointBodies(o, j);
    Eigen::Matrix<double, 6, 6> diagonal = ja[j] * inverse_mass[a] * ja[j].transpose() +
                                           jb[j] * inverse_mass[b] * jb[j].transpose();
    diagonal.diagonal() += compliance[j];
    AddBlock(6 * j, 6 * j, diagonal, &triplets);
  }
  // Two joints couple through each movable body they share (a clique per body).
  for (int body = 0; body < num_bodies; ++body) {
    if (!movable[body]) continue;
    const auto& acting = joints_of_body[body];
    for (size_t m = 0; m < acting.size(); ++m) {
      for (size_t n = m + 1; n < acting.size(); ++n) {
        auto [i, i_is_b] = acting[m];
        auto [k, k_is_b] = acting[n];
        if (i > k) {
          std::swap(i, k);
          std::swap(i_is_b, k_is_b);
        }
        const Jacobian& ji = i_is_b ? jb[i] : ja[i];
        const Jacobian& jk = k_is_b ? jb[k] : ja[k];
        const Eigen::Matrix<double, 6, 6> coupling = ji * inverse_mass[body] * jk.transpose();
        AddBlock(6 * i, 6 * k, coupling, &triplets);
        AddBlock(6 * k, 6 * i, coupling.transpose(), &triplets);
      }
    }
  }
  SparseMatrix matrix(6 * num_joints, 6 * num_joints);
  matrix.setFromTriplets(triplets.begin(), triplets.end());
  matrix.makeCompressed();
  return matrix;
}

Chain MakeChain(const RigidBodyChainOptions& o, const Vector& bend_angles,
                const std::vector<Vector3>& axes, const Vector& log10_moduli) {
  Chain chain;
  chain.orientations.resize(o.num_joints + 1);
  chain.orientations[0] = Eigen::Quaterniond::Identity();
  for (int j = 0; j < o.num_joints; ++j) {
    chain.orientations[j + 1] = chain.orientations[JointBodies(o, j).first] *
                                Eigen::Quaterniond(Eigen::AngleAxisd(bend_angles[j], axes[j]));
  }
  chain.log10_moduli = log10_moduli;
  return chain;
}

struct ChainRandomness {
  Vector angles, phases, log10_moduli;
  std::vector<Vector3> axes;
};

ChainRandomness DrawChain(const RigidBodyChainOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  ChainRandomness c;
  c.angles.resize(o.num_joints);
  c.phases.resize(o.num_joints);
  c.log10_moduli.resize(o.num_joints);
  c.axes.resize(o.num_joints);
  for (int j = 0; j < o.num_joints; ++j) {
    c.angles[j] = o.max_bend_angle * (2 * unit(rng) - 1);
    c.phases[j] = 2 * M_PI * unit(rng);
    c.log10_moduli[j] =
        o.min_log10_modulus + (o.max_log10_modulus - o.min_log10_modulus) * unit(rng);
    const double a = 2 * M_PI * unit(rng);
    c.axes[j] = Vector3(std::cos(a), std::sin(a), 0.0);  // bending about axes normal to tangent
  }
  return c;
}

}  // namespace

RandomSpdSystem MakeRandomSpdSystem(const RandomSpdOptions& options) {
  const int n = options.size;
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> column(0, std::max(n - 1, 0));
  std::vector<Eigen::Triplet<double>> triplets;
  Vector row_sums = Vector::Zero(n);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < options.off_diagonals_per_row / 2; ++k) {
      const int j = column(rng);
      if (j == i) continue;
      const double value = 2 * unit(rng) - 1;
      triplets.emplace_back(i, j, value);
      triplets.emplace_back(j, i, value);
      row_sums[i] += std::abs(value);
      row_sums[j] += std::abs(value);
    }
  }
  // Duplicate (i, j) pairs are summed by setFromTriplets; |sum| <= sum of |values| keeps the bound.
  for (int i = 0; i < n; ++i) triplets.emplace_back(i, i, row_sums[i] + 1.0 + unit(rng));
  RandomSpdSystem system;
  system.matrix.resize(n, n);
  system.matrix.setFromTriplets(triplets.begin(), triplets.end());
  system.scaling.resize(n);
  const double log_spread = std::log(std::max(options.scale_spread, 1.0));
  for (int i = 0; i < n; ++i) system.scaling[i] = std::exp(log_spread * (2 * unit(rng) - 1));
  system.matrix = system.scaling.asDiagonal() * system.matrix * system.scaling.asDiagonal();
  system.matrix.makeCompressed();
  const double min_scale = n > 0 ? system.scaling.minCoeff() : 1.0;
  system.min_eigenvalue_lower_bound = min_scale * min_scale;
  return system;
}

SparseMatrix MakeRigidBodyChainSystem(const RigidBodyChainOptions& options) {
  const ChainRandomness c = DrawChain(options);
  return AssembleChain(options, MakeChain(options, c.angles, c.axes, c.log10_moduli));
}

ChainSystemSequence::ChainSystemSequence(const RigidBodyChainOptions& options,
                                         double time_per_system)
    : options_(options), time_per_system_(time_per_system) {
  std::mt19937_64 rng(options.seed + 7919);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const int n = size();
  std::uniform_real_distribution<double> frequency(0.5, 3.0);  // rad per unit time
  solution_base_.resize(n);
  solution_frequency_.resize(n);
  solution_phase_.resize(n);
  for (int i = 0; i < n; ++i) {
    // Position rows carry larger multipliers than rotation rows, as in rods.
    const double magnitude = (i % 6) < 3 ? 1.0 : 1e-3;
    solution_base_[i] = magnitude * unit(rng);
    solution_frequency_[i] = frequency(rng);
    solution_phase_[i] = M_PI * unit(rng);
  }
}

void ChainSystemSequence::System(int index, SparseMatrix* matrix, Vector* rhs) const {
  const ChainRandomness c = DrawChain(options_);
  const double t = index * time_per_system_;
  Vector angles(options_.num_joints);
  for (int j = 0; j < options_.num_joints; ++j) angles[j] = c.angles[j] * std::cos(t + c.phases[j]);
  *matrix = AssembleChain(options_, MakeChain(options_, angles, c.axes, c.log10_moduli));
  // b(t) = S(t) x(t) with a smoothly varying solution x(t) of rod-like component magnitudes; each
  // component has its own frequency, so the solutions do not lie in a low-dimensional subspace.
  const Vector solution =
      solution_base_.array() *
      (1.0 + 0.5 * (solution_frequency_.array() * t + solution_phase_.array()).sin());
  *rhs = *matrix * solution;
}

void DiffusionSystemSequence::System(int index, SparseMatrix* matrix, Vector* rhs) const {
  const int g = options_.grid;
  const double h = 1.0 / (g + 1);
  const double shift = options_.drift * index;
  // The coefficient at a point; the flux between neighbours uses its value at their midpoint.
  auto coefficient = [&](double x, double y) {
    return 1.0 + options_.contrast * (1.0 + std::sin(2 * M_PI * (x + shift))) *
                     (1.0 + std::cos(2 * M_PI * y)) / 4.0;
  };
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(static_cast<size_t>(5) * g * g);
  rhs->resize(g * g);
  for (int j = 0; j < g; ++j) {
    for (int i = 0; i < g; ++i) {
      const int row = j * g + i;
      const double x = (i + 1) * h, y = (j + 1) * h;
      const double west = coefficient(x - h / 2, y), east = coefficient(x + h / 2, y);
      const double south = coefficient(x, y - h / 2), north = coefficient(x, y + h / 2);
      triplets.emplace_back(row, row, (west + east + south + north) / (h * h));
      if (i > 0) triplets.emplace_back(row, row - 1, -west / (h * h));
      if (i + 1 < g) triplets.emplace_back(row, row + 1, -east / (h * h));
      if (j > 0) triplets.emplace_back(row, row - g, -south / (h * h));
      if (j + 1 < g) triplets.emplace_back(row, row + g, -north / (h * h));
      (*rhs)[row] = 1.0 + std::sin(M_PI * x) * std::cos(M_PI * (y + 0.5 * shift)) +
                    0.5 * std::sin(3 * M_PI * (x + y + shift));
    }
  }
  matrix->resize(g * g, g * g);
  matrix->setFromTriplets(triplets.begin(), triplets.end());
  matrix->makeCompressed();
}

}  // namespace warmstart::testing
