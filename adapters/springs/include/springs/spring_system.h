// The linear system of one Newton iteration of the backward Euler step,
// A = (1 + h c) M + h^2 K, over the free particles' velocity updates, as a
// warmstart::LinearOperator: a CSR matrix whose pattern is laid out once per model and whose
// values are filled in place by 3x3 blocks in every iteration.
//
// Design note. The unknowns are dv of the free particles, three per particle, in free-particle
// order (SpringModel::free_index); pinned particles are eliminated, not kept as identity rows:
// their dv is zero by definition, so their columns only add their spring's Hessian to the free
// particle's diagonal block. Elimination keeps only real unknowns: no solver spends work on rows
// whose answer is known, every row of A is in kg (an identity row would put an eigenvalue 1
// among eigenvalues of order m + h^2 k, e.g. 1e-3 kg, widening the spectrum that unpreconditioned
// CG pays for), and the layout (and a graph encoding's outputs) cover exactly the unknowns. The
// price is the index map free_index, paid once in SetStructure. Block (p, q) of A is 3x3: the
// diagonal block (1 + h c) m_p I + h^2 sum of the Hessians H+ of p's springs, the off-diagonal
// block -h^2 sum of the H+ of the springs between p and q (both free). A is symmetric positive
// definite because M > 0 and every H+ is positive semidefinite (spring_kernels.h).
//
// SetStructure sorts each block row's column blocks, lays out the CSR arrays (allocates) and
// records, for every spring, where its blocks sit in the value array; Assemble then writes the
// blocks through those positions (no allocation, no setFromTriplets, no search). The layout is
// one block of three per free particle keyed by its particle index, so keyed warm starts stay
// right if a model variant pins or frees particles.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "springs/spring_model.h"
#include "warmstart/linear_operator.h"
#include "warmstart/unknown_layout.h"

namespace springs {

/// What a step hands to the parts that need the state behind a system (a learned warm start
/// encodes the particles' current iterate): carried by the SpringSystem being solved, valid
/// while that system's solve runs.
struct SpringStepContext {
  const SpringModel* model = nullptr;
  const Eigen::VectorXd* positions = nullptr;   ///< x^j = x_n + h v^j, 3 per particle, m.
  const Eigen::VectorXd* velocities = nullptr;  ///< v^j, 3 per particle, m/s.
  double time_step_in_seconds = 0;              ///< h, s.
  int outer_iteration = 0;                      ///< j, the Newton iteration.
};

class SpringSystem final : public warmstart::LinearOperator {
 public:
  /// Lays out the pattern and the layout for `model` (allocates; once per model). The values are
  /// zero until Assemble.
  void SetStructure(const SpringModel& model);

  /// Fills A = mass_factor M + h^2 K from one projected Hessian per spring (N/m, in the model's
  /// spring order) and the time step h in s; mass_factor = 1 + h c (dimensionless). Needs
  /// SetStructure with the same model first. Does not allocate.
  void Assemble(const SpringModel& model, const std::vector<Matrix3>& spring_hessians,
                double mass_factor, double time_step_in_seconds);

  int rows() const override { return num_rows_; }
  int cols() const override { return num_rows_; }
  /// y = A x, CSR SpMV.
  void Apply(const Eigen::Ref<const warmstart::Vector>& x,
             Eigen::Ref<warmstart::Vector> y) const override;
  bool Diagonal(warmstart::Vector* diagonal) const override;
  /// block_size 3: the particles' diagonal blocks as assembled; any other size: read from the
  /// matrix.
  bool BlockDiagonal(int block_size, std::vector<warmstart::Matrix>* blocks) const override;
  const warmstart::SparseMatrix* sparse_matrix() const override { return &matrix_; }
  /// One block of 3 per free particle, keyed by the particle index.
  const warmstart::UnknownLayout* layout() const override { return &layout_; }

  /// Set by the step before each solve (see SpringStepContext).
  void set_context(const SpringStepContext& context) { context_ = context; }
  const SpringStepContext& context() const { return context_; }

  /// The assembled diagonal blocks, one per free particle.
  const std::vector<Matrix3>& diagonal_blocks() const { return diagonal_blocks_; }
  /// Stored 3x3 blocks: free particles plus the distinct free-free particle pairs joined by
  /// springs, counted once per side (the pattern has 9 entries per stored block).
  int num_stored_blocks() const { return num_stored_blocks_; }

 private:
  int num_rows_ = 0;
  int num_stored_blocks_ = 0;
  SpringStepContext context_;
  warmstart::SparseMatrix matrix_;
  warmstart::UnknownLayout layout_;
  std::vector<Matrix3> diagonal_blocks_;
  // Per free particle p: offset of its diagonal block inside its block row (in scalar columns
  // from the row's first entry; the same for the three rows of the block row).
  std::vector<int> diagonal_position_;
  // Per spring: its block in the row of a (column b) and in the row of b (column a), or -1 when
  // either end is pinned (then the spring has no off-diagonal block).
  std::vector<int> position_in_row_of_a_, position_in_row_of_b_;
};

/// The step context of `op` if it is a SpringSystem driven by a step, else nullptr.
const SpringStepContext* SpringContextOf(const warmstart::LinearOperator& op);

}  // namespace springs
