// Generators of SPD test systems for tests, benchmarks and examples (target warmstart_testing):
// sparse diagonally dominant matrices with optional bad row scaling, block-tridiagonal systems
// J M^-1 J^T + C of random rigid-body chains (the shape of a rod's constraint projection), and
// slowly varying sequences of such systems and of 2D diffusion problems for warm-start and
// recycling studies.
#pragma once

#include <cstdint>

#include "warmstart/types.h"

namespace warmstart::testing {

struct RandomSpdOptions {
  int size = 100;
  int off_diagonals_per_row = 4;  ///< Random symmetric off-diagonal entries per row (about).
  /// Symmetric scaling D A D with D log-uniform in [1/scale_spread, scale_spread]; 1 = none.
  /// Large spreads give condition numbers ~scale_spread^4 that Jacobi scaling removes, as in rods.
  double scale_spread = 1.0;
  uint64_t seed = 1;
};

/// A = D (B + diag) D with B random sparse symmetric and the diagonal making B + diag strictly
/// diagonally dominant with margin 1, so lambda_min(B + diag) >= 1.
struct RandomSpdSystem {
  SparseMatrix matrix;
  Vector scaling;  ///< The diagonal of D.
  /// A lower bound on lambda_min(A): min(D)^2 (Gershgorin on B + diag gives 1).
  double min_eigenvalue_lower_bound = 0;
};
RandomSpdSystem MakeRandomSpdSystem(const RandomSpdOptions& options);

struct RigidBodyChainOptions {
  int num_joints = 30;            ///< Number of 6x6 diagonal blocks.
  double link_length = 0.1;       ///< m, distance between neighbouring body centres.
  double radius = 0.05;           ///< m, of the cylindrical links.
  double density = 1000.0;        ///< kg/m^3.
  double time_step = 0.02;        ///< s; compliances are divided by time_step^2.
  double min_log10_modulus = 4.0; ///< Young's modulus per joint: 10^U(min, max) Pa.
  double max_log10_modulus = 6.0;
  double max_bend_angle = 0.3;    ///< rad, random bend between neighbouring links.
  bool fix_first_body = true;     ///< Zero inverse mass for body 0 (a clamped end).
  uint64_t seed = 1;
  /// Joint j joins body (j / branching) to body j + 1, in breadth-first order: 1 is a chain
  /// (block tridiagonal); 2 or more a tree, whose blocks sharing a body form a clique of the
  /// block graph (loop-free, not block tridiagonal). >= 1.
  int branching = 1;
  /// Adds one more joint (block num_joints, elastic in stretch: 1e-4 m/N) between the last body
  /// and body 1, closing a loop through the tree. The loop shows in the block pattern only if
  /// it avoids the fixed body 0 and is not a triangle of blocks (check the pattern).
  bool close_loop = false;
};

/// S = J M^-1 J^T + alpha_tilde for num_joints + 1 cylindrical links joined by 6-row joints
/// (3 point-coincidence rows, 3 relative-rotation rows) as a chain or tree (`branching`), plus
/// the closing joint if asked: 6 (num_joints + close_loop) rows, SPD.
SparseMatrix MakeRigidBodyChainSystem(const RigidBodyChainOptions& options);

/// A smooth sequence A(t) = S(chain at time t) with bend angles varying as cos(t + phase), and
/// b(t) = A(t) x(t) for a solution whose components oscillate with their own frequencies: the
/// situation of consecutive time steps of a simulation.
class ChainSystemSequence {
 public:
  explicit ChainSystemSequence(const RigidBodyChainOptions& options, double time_per_system = 0.02);
  /// The system number `index` of the sequence.
  void System(int index, SparseMatrix* matrix, Vector* rhs) const;
  int size() const { return 6 * (options_.num_joints + (options_.close_loop ? 1 : 0)); }

 private:
  RigidBodyChainOptions options_;
  double time_per_system_;
  Vector solution_base_, solution_frequency_, solution_phase_;
};

/// A slowly varying sequence of 2D diffusion systems -div(c_t grad u) = f on the unit square,
/// 5-point finite differences on a grid x grid interior mesh with zero Dirichlet boundary, whose
/// coefficient c_t(x, y) = 1 + contrast (1 + sin(2 pi (x + drift t))) (1 + cos(2 pi y)) / 4 moves
/// with t: the low modes change a little from one system to the next, as in a time-stepped
/// implicit solve. The right-hand sides f_t are smooth and change with t too. SPD, condition
/// number about grid^2 (times the contrast).
struct DiffusionSequenceOptions {
  int grid = 30;           ///< Interior points per side (grid^2 unknowns), >= 1.
  double contrast = 10.0;  ///< max c / min c - 1, >= 0.
  double drift = 0.01;     ///< Shift of the coefficient per system, in domain lengths.
};
class DiffusionSystemSequence {
 public:
  explicit DiffusionSystemSequence(const DiffusionSequenceOptions& options) : options_(options) {}
  /// The system number `index` of the sequence.
  void System(int index, SparseMatrix* matrix, Vector* rhs) const;
  int size() const { return options_.grid * options_.grid; }

 private:
  DiffusionSequenceOptions options_;
};

}  // namespace warmstart::testing
