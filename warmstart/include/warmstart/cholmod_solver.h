// The direct reference: sparse Cholesky through SuiteSparse CHOLMOD.
//
// Design note. This is what a user would pick instead of an iterative solver, and the ground truth
// for accuracy. The symbolic analysis (fill-reducing ordering, elimination tree) is kept and reused
// while the sparsity pattern stays the same, which is the case for every step of a simulation; only
// the numeric factorisation is redone, and not even that when the values are bitwise those of the
// last factorisation (only the right-hand side changed). The initial guess is ignored. Iterations count the steps of
// iterative refinement (0 unless the first solve missed the residual test); the residual is
// recomputed from the solution so its accuracy is visible in the summary. The residual test is the
// stopping rule of the solve's StoppingCriteria: a direct solve whose residual exceeds
// max(rtol ||b||, atol) after the refinements reports kNumericalFailure (ill-conditioning), never
// kConverged; the criteria's iteration budget is not used (at most two refinement steps).
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "warmstart/linear_solver.h"

namespace warmstart {

enum class CholmodFactorization {
  kAutomatic,   ///< CHOLMOD's own choice.
  kSimplicial,  ///< Up-looking LDL'; the right choice for chains and trees (rods).
  kSupernodal,  ///< BLAS-based supernodal LL'; for denser, 2D/3D-like patterns.
};

/// The fill-reducing ordering of the symbolic analysis.
enum class CholmodOrdering {
  kDefault,           ///< CHOLMOD's: AMD, and METIS too when AMD's fill is poor.
  kMetis,             ///< METIS nested dissection (meshes with loops: less fill than AMD).
  kNestedDissection,  ///< CHOLMOD's own nested dissection over METIS (NESDIS).
};

struct CholmodOptions {
  CholmodFactorization factorization = CholmodFactorization::kSimplicial;
  CholmodOrdering ordering = CholmodOrdering::kDefault;
  bool reuse_symbolic_analysis = true;  ///< Keep the analysis while the pattern is unchanged.
  /// Skip the numeric factorisation when the matrix is bitwise the last factorised one (a
  /// re-solve with only a new right-hand side, as in an active-set loop whose sets stay).
  bool reuse_factorization = true;
};

class CholmodSolver final : public LinearSolver {
 public:
  explicit CholmodSolver(const CholmodOptions& options = {});
  ~CholmodSolver() override;
  CholmodSolver(const CholmodSolver&) = delete;
  CholmodSolver& operator=(const CholmodSolver&) = delete;

  std::string Name() const override;
  /// Entries, SPD; ignores the guess; no bounds.
  SolverRequirements requirements() const override;

  const FactorizationStatistics* factorization() const override;
  /// Bytes of the factor held between solves: simplicial, nnz(L) values and row indices plus
  /// per column its pointer, count and links; supernodal, the supernodes' values (xsize), row
  /// indices (ssize) and per-supernode pointers; both, the permutation and column counts. 0
  /// before the first analysis. CHOLMOD's workspace in cholmod_common is not counted.
  std::size_t FactorizationBytes() const;

 protected:
  void DoSolve(const LinearOperator& op, const Vector& rhs, const StoppingCriteria& criteria,
               const Bounds* bounds, Vector* x, SolveSummary* summary) override;

 private:
  struct Impl;
  CholmodOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace warmstart
