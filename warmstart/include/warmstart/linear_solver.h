// The interface every linear solver of the library implements, so that simulators can take any of
// them (conjugate gradient, Gauss-Seidel, CHOLMOD, an adapter's own direct solver) at run time.
//
// Design note. A solver is an options struct (its configuration: preconditioner, block size, ...)
// given at construction, plus a Solve(op, rhs, criteria, x) call in which `x` is the initial
// guess on entry and the solution on exit, as in Eigen, and the stopping rule is a per-solve
// argument, as Ceres passes its per-solve options: a simulator changes the target from one solve
// to the next (per_step, Eisenstat-Walker) without mutating the solver. Every solver applies the
// same rule, ||b - A x|| <= max(rtol ||b||, atol), relative to ||b|| and not to the initial
// residual, so a good guess is never penalised with a tighter target.
//
// Solve is the one checked entry point (non-virtual, as in Drake's SolverBase): it validates the
// criteria, sizes, aliasing, finiteness of b, of the guess and of the matrix, and what the solver
// requires of the operator (requirements(): entries, SPD, bounds), answers the trivial systems
// (n = 0, b = 0), times the call and fills the summary's common fields; only then does it call
// DoSolve. Whatever DoSolve does, Solve guarantees on exit: invalid input leaves x as it was; a
// reported convergence has a finite x; a non-finite x is never returned (the guess is restored
// and the outcome is kNumericalFailure). Solve never throws.
#pragma once

#include <string>

#include "warmstart/linear_operator.h"
#include "warmstart/solve_summary.h"
#include "warmstart/types.h"

namespace warmstart {

/// The per-call stopping rule.
struct StoppingCriteria {
  int max_num_iterations = 1000;    ///< >= 0; 0 only evaluates the guess.
  double relative_tolerance = 1e-6; ///< rtol, in [0, 1).
  double absolute_tolerance = 0.0;  ///< atol, >= 0, in the units of b.
  bool IsValid(std::string* error) const;
  /// max(rtol * rhs_norm, atol).
  double Threshold(double rhs_norm) const;
};

/// Box bounds lower <= x <= upper on the unknowns (unilateral rows such as contacts). An empty
/// vector means no bound on that side. Only solvers whose requirements() say honours_bounds accept
/// them; for a bounded solve the residual of the stopping rule is the projected one (rows at a
/// bound count only the part of b - A x that pushes out of the box).
struct Bounds {
  Vector lower;  ///< rows() entries or empty (-inf).
  Vector upper;  ///< rows() entries or empty (+inf).
};

/// What a solver needs from the operator and does with the guess: callers ask this instead of
/// keeping lists of solver types.
struct SolverRequirements {
  bool needs_matrix_entries = false;   ///< Rejects matrix-free operators (no sparse_matrix()).
  bool needs_symmetric_positive_definite = true;  ///< Rejects operators declared kGeneral.
  bool uses_initial_guess = true;      ///< Starts from x (false: direct solvers ignore it).
  bool honours_bounds = false;         ///< Accepts Bounds.
  /// Solves only block-tridiagonal matrices with 6x6 blocks (e.g. a rod's chain solver); other
  /// patterns are rejected as invalid input by the solver.
  bool needs_block_tridiagonal = false;
  /// Solves only matrices of 6x6 blocks whose block graph is loop-free: a tree of cliques, each
  /// edge in one clique and the graph of blocks and cliques a forest (e.g. a rod tree's solver);
  /// other patterns are rejected as invalid input by the solver.
  bool needs_loop_free_blocks = false;
};

/// What a factorising (direct) solver has done over its lifetime (LinearSolver::factorization).
struct FactorizationStatistics {
  int num_symbolic_analyses = 0;      ///< 1 for a sequence whose pattern never changes.
  int num_numeric_factorizations = 0;
  int num_reused_factorizations = 0;  ///< Solves that reused the last factor (the same matrix).
  /// Entries of the factor L at the last analysis (its fill under the fill-reducing ordering),
  /// -1 before the first.
  double factor_nonzeros = -1;
  double factorization_seconds = 0;  ///< Wall time of all numeric factorisations, s.
  double analysis_seconds = 0;       ///< Wall time of all symbolic analyses, s.
};

class LinearSolver {
 public:
  virtual ~LinearSolver() = default;

  /// Solves A x = b (within `bounds` when given). `x` holds the initial guess (any finite vector
  /// of size rows(), or empty for the zero guess; direct solvers ignore it) and receives the
  /// solution. See the design note for what is checked and guaranteed.
  SolveSummary Solve(const LinearOperator& op, const Vector& rhs, const StoppingCriteria& criteria,
                     Vector* x, const Bounds* bounds = nullptr);

  /// Short name with the essential options, e.g. "conjugate_gradient(jacobi)".
  virtual std::string Name() const = 0;
  virtual SolverRequirements requirements() const = 0;
  /// A factorising solver's counters (CHOLMOD, the block Cholesky); nullptr for the others.
  virtual const FactorizationStatistics* factorization() const { return nullptr; }

 protected:
  /// The solve itself, called by Solve after every check passed, with rhs_norm > 0, rows() > 0,
  /// a finite guess of the right size in *x (for solvers that ignore the guess, *x as the caller
  /// passed it: write the solution only on success, so that a failure leaves it untouched) and,
  /// in *summary, the solver name, rhs_norm and tolerance filled in. Fills termination_type, message,
  /// num_iterations, initial and final residual norms (recomputed from x, not a recurrence).
  /// `bounds` is non-null only for solvers that honour bounds (checked: sizes, lower <= upper).
  virtual void DoSolve(const LinearOperator& op, const Vector& rhs,
                       const StoppingCriteria& criteria, const Bounds* bounds, Vector* x,
                       SolveSummary* summary) = 0;

 private:
  Vector guess_;  // the guess as given, restored on invalid input or a non-finite result
};

/// ||b - A x|| for a bounded problem (the projected gradient of 1/2 x'Ax - b'x): rows with x at
/// its lower bound count only b - A x > 0 (the part that would move x into the box), rows at the
/// upper bound only b - A x < 0; free rows count whole. Zero exactly at the box-constrained
/// solution (for SPD A, the solution of the bounded linear complementarity problem).
/// `work` is scratch space (rows() entries, resized if needed).
double ProjectedResidualNorm(const LinearOperator& op, const Vector& rhs, const Bounds& bounds,
                             const Vector& x, Vector* work);

}  // namespace warmstart
