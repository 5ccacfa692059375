// Gauss-Seidel and SOR, point or block, with forward or symmetric sweeps.
//
// Design note. One iteration is one sweep (a symmetric sweep is a forward and a backward sweep and
// counts as one iteration). Block Gauss-Seidel inverts the block_size x block_size diagonal blocks
// once per solve (Cholesky for operators declared SPD, full-pivoting LU otherwise) and updates a
// whole block at a time; block_size 1 is point Gauss-Seidel. The stopping rule is tested on the true residual,
// computed every `residual_check_interval` sweeps (each test costs one matrix-vector product).
// It needs the entries of A: a matrix-free operator is rejected with kInvalidInput. Point
// Gauss-Seidel (block_size 1) honours bounds: each update is clamped to [lower, upper], which
// is projected Gauss-Seidel, the classical solver of the bounded (box) linear complementarity
// problems of contacts; its stopping rule then uses the projected residual
// (ProjectedResidualNorm).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <string>
#include <vector>

#include "warmstart/linear_solver.h"

namespace warmstart {

enum class SweepType { kForward, kSymmetric };

/// The solver's configuration; the stopping rule (budget in sweeps) is the StoppingCriteria of
/// each Solve.
struct GaussSeidelOptions {
  int block_size = 1;                ///< >= 1; 1 is point Gauss-Seidel, 6 suits rods' joints.
  double relaxation = 1.0;           ///< SOR factor omega in (0, 2); 1 is Gauss-Seidel.
  SweepType sweep = SweepType::kForward;
  int residual_check_interval = 1;   ///< >= 1 sweeps between residual tests.
  bool record_residual_history = false;
  bool IsValid(std::string* error) const;
};

class GaussSeidelSolver final : public LinearSolver {
 public:
  explicit GaussSeidelSolver(const GaussSeidelOptions& options = {});

  std::string Name() const override;
  /// Needs the entries; SPD or not (converges for SPD and strictly diagonally dominant A);
  /// bounds with point sweeps (block_size 1) only.
  SolverRequirements requirements() const override;

  const GaussSeidelOptions& options() const { return options_; }

 protected:
  void DoSolve(const LinearOperator& op, const Vector& rhs, const StoppingCriteria& criteria,
               const Bounds* bounds, Vector* x, SolveSummary* summary) override;

 private:
  GaussSeidelOptions options_;
  // The inverse diagonal blocks, one after the other, in Eigen's 64-byte aligned storage: the
  // in-place solves that form them vectorise by runtime address, so an unaligned buffer would
  // make the rounding depend on the heap's state.
  Vector inverse_values_;
  Eigen::LLT<Matrix> llt_;              // reused factorisations
  Eigen::FullPivLU<Matrix> lu_;
  Vector residual_, x_start_;
};

SolveSummary SolveGaussSeidel(const GaussSeidelOptions& options, const StoppingCriteria& criteria,
                              const LinearOperator& op, const Vector& rhs, Vector* x);

}  // namespace warmstart
