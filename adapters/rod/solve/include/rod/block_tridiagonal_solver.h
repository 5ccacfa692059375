// The exact reference solver for rods: block LDL^T (block Thomas) of the block-tridiagonal
// projection matrix, linear in the number of joints, as a warmstart::LinearSolver so that a
// simulator can pick it like any other ("direct").
//
// Design note. For D_j, U_j the diagonal and upper 6x6 blocks, the factorisation is
// D'_0 = D_0, G_j = D'_j^-1 U_j, D'_{j+1} = D_{j+1} - U_j^T G_j (each D'_j kept as a 6x6
// Cholesky), then z_j = b_j - G_{j-1}^T z_{j-1} forward and x_j = D'_j^-1 z_j - G_j x_{j+1}
// backward: about 110 flops per 6x6 block operation and no fill. The blocks come straight from a
// rod::ProjectionSystem; any other operator must expose a sparse matrix whose 6x6 blocks outside
// the tridiagonal band are zero (others are rejected as invalid input). The guess is ignored and
// 0 iterations are reported. If the recomputed residual exceeds the tolerance of the solve's
// criteria, up to max_num_refinements steps of iterative refinement are taken (stiff rods,
// E = 1e10 Pa, reach condition numbers near 1e15); the residual still above it is reported as
// kNumericalFailure with the finite solution kept.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "rod/rod_model.h"
#include "warmstart/linear_solver.h"

namespace rod {

struct BlockTridiagonalOptions {
  int max_num_refinements = 2;  ///< >= 0.
  bool IsValid(std::string* error) const;
};

class BlockTridiagonalSolver final : public warmstart::LinearSolver {
 public:
  explicit BlockTridiagonalSolver(const BlockTridiagonalOptions& options = {});

  std::string Name() const override { return "block_tridiagonal_ldlt"; }
  /// SPD, block tridiagonal with 6x6 blocks (the entries or a ProjectionSystem's blocks); ignores
  /// the guess; no bounds.
  warmstart::SolverRequirements requirements() const override;

  /// Factorises the given blocks (upper.size() == diagonal.size() - 1). False if a pivot block
  /// is not positive definite or not finite.
  bool Factorize(const std::vector<Matrix6>& diagonal, const std::vector<Matrix6>& upper);
  /// Solves with the last factorisation (rhs and x of size 6 * blocks; may alias).
  void SolveFactorized(const warmstart::Vector& rhs, warmstart::Vector* x) const;
  /// Solves in place with the last factorisation restricted to blocks [first_block, end_block)
  /// (x of size 6 * (end_block - first_block)): exact when the upper blocks that join the range
  /// to the rest are zero (a run of joints that shares no segment with the others, e.g. one rod
  /// of a model without junctions), since their gains then vanish.
  void SolveFactorizedRange(int first_block, int end_block, Eigen::Ref<Eigen::VectorXd> x) const;

 protected:
  void DoSolve(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
               const warmstart::StoppingCriteria& criteria, const warmstart::Bounds* bounds,
               warmstart::Vector* x, warmstart::SolveSummary* summary) override;

 private:
  BlockTridiagonalOptions options_;
  // The factors live in 64-byte aligned storage: Eigen's 6x6 Cholesky and its triangular solves
  // choose their vectorisation from the runtime address (mod 64 with AVX-512), so with the
  // default allocator (32-byte alignment) the rounding depended on the heap's state, e.g. on the
  // length of a file name given on the command line.
  std::vector<Eigen::LLT<Matrix6>, Eigen::aligned_allocator<Eigen::LLT<Matrix6>>> pivots_;
  std::vector<Matrix6, Eigen::aligned_allocator<Matrix6>> gains_;  // G_j
  std::vector<Matrix6> extracted_diagonal_, extracted_upper_;
  warmstart::Vector residual_, correction_;
};

}  // namespace rod
