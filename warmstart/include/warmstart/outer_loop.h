// The generic outer loop of a Newton-like nonlinear solve: evaluate the residual, linearise,
// predict a guess, solve the linear system to the inner stopping policy's target, apply the
// correction (damped by a backtracking line search if asked), until the nonlinear residual is
// below a tolerance or the outer iterations run out. Any adapter whose step is such a loop (an
// XPBD constraint projection, an implicit Euler step with Newton iterations) implements
// LinearizedProblem and gets the solvers, warm starts, stopping policies and convergence
// reporting of the library, measured the same way.
//
// Design note. With x_j the iterate after j corrections, the loop runs
//   problem.Evaluate(0)                     residual, violation and merit at x_0;
//   for j = 0, 1, ...:
//     Violation() < tol?                    stop: converged (only with a tolerance > 0);
//     j == max_num_outer_iterations?        stop: the cap (unconverged if tol > 0);
//     problem.Linearize(j)                  the system A_j at x_j (rhs b_j = -residual);
//     stopping.Next(j, ||b_j||)             the criteria, absolute target capped by
//                                           InnerToleranceCap(tol) so that a solve can never
//                                           "converge" to a correction too small to matter;
//     warm_start.BeginOuterIteration(j), predict (timed as "guess"), solve, observe;
//     apply the correction                  unless the solve gave no usable x (counted);
//                                           with the line search: x_j + s dx, s = 1, 1/2, ...
//                                           until the merit decreases enough (below);
//     problem.AfterCorrection(j)            e.g. a separate contact pass;
//     problem.Evaluate(j + 1)               (the line search's last evaluation is reused).
// So the residual is known at every iterate, the last one included: OuterLoopSummary::violations
// has one entry per iterate and final_violation says where the step really ended (with a
// tolerance and a problem that supports it, an unconverged solve returns to its best iterate,
// OuterLoopSummary::final_iterate). A solve that
// does not converge still applies its (finite) result and is counted; nothing is hidden.
//
// Line search (inexact Newton backtracking, Eisenstat and Walker 1994, "Globally convergent
// inexact Newton methods"): with eta = ||b_j - A_j dx|| / ||b_j|| the linear solve's relative
// residual and phi the problem's Merit() (a norm of the residual), the step s is accepted once
//   phi(x_j + s dx) <= (1 - t (1 - min(eta, 1)) s) phi(x_j),   t = 1e-4,
// halving s up to max_num_halvings times. If no trial passes, the trial with the smallest merit is
// kept and the line search is counted as failed (reported per step, never silent). Near a
// solution the full step passes at once and Newton keeps its rate; the cost of a trial is one
// Evaluate, no solve.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "warmstart/inner_stopping.h"
#include "warmstart/linear_solver.h"
#include "warmstart/option_schema.h"
#include "warmstart/warm_start.h"

namespace warmstart {

/// The adapter's side of the outer loop.
class LinearizedProblem {
 public:
  virtual ~LinearizedProblem() = default;
  /// Evaluates the nonlinear residual at the current iterate (`iterate` = corrections applied so
  /// far in this solve): afterwards rhs() (= -residual), Violation() and Merit() refer to it.
  /// Called once per iterate, and once per trial of the line search; should be cheaper than
  /// Linearize (no Jacobians, no assembly).
  virtual void Evaluate(int iterate) = 0;
  /// Forms system() at the iterate of the last Evaluate (outer iteration `outer_iteration`, 0 is
  /// the first of the nonlinear solve).
  virtual void Linearize(int outer_iteration) = 0;
  virtual const LinearOperator& system() const = 0;
  virtual const Vector& rhs() const = 0;
  /// The nonlinear residual at the last Evaluate, in the units of the outer tolerance (e.g. max
  /// over rows of a scaled |C + alpha_tilde lambda|).
  virtual double Violation() const = 0;
  /// The line search's merit at the last Evaluate (default ||rhs()||_2); must be a norm of the
  /// residual, so that a Newton correction decreases it to first order.
  virtual double Merit() const { return rhs().norm(); }
  /// The largest absolute target on ||b - A dx|| that still lets Violation() fall below
  /// `violation_tolerance` (default: no cap). Without it, a policy's absolute target (per_step's
  /// rtol ||b_0||, eisenstat_walker's floor) can be met by a zero correction while the violation
  /// is above the tolerance, and the outer loop stalls.
  virtual double InnerToleranceCap(double violation_tolerance) const {
    (void)violation_tolerance;
    return std::numeric_limits<double>::infinity();
  }
  /// Called once per outer iteration with the solution of the last system, before it is applied
  /// (and before any trial of the line search). A problem whose unknowns obey conditions the
  /// linear system does not state (contact multipliers that must stay >= 0, decided by an active
  /// set) may replace it by its own representation of the correction, of any size; the line
  /// search then scales that, so ApplyCorrection must be linear in it. Default: unchanged.
  virtual void PrepareCorrection(Vector* correction) { (void)correction; }
  /// Applies `correction` (the prepared correction, possibly scaled by the line search) to the
  /// iterate.
  virtual void ApplyCorrection(const Vector& correction) = 0;
  /// Bounds on the correction (e.g. contact multipliers that must stay >= 0), or nullptr.
  virtual const Bounds* CorrectionBounds() const { return nullptr; }
  /// Line search support: SaveIterate remembers the current iterate, RestoreIterate returns to it
  /// (the problem's own workspaces). Problems that return false from SupportsLineSearch are never
  /// asked, and OuterLoop::Run ignores OuterLoopOptions::line_search for them.
  virtual bool SupportsLineSearch() const { return false; }
  virtual void SaveIterate() {}
  virtual void RestoreIterate() {}
  /// Best-iterate support, a second slot like the line search's: SaveBestIterate remembers the
  /// current iterate, RestoreBestIterate returns to it. With a tolerance, a solve that ends above
  /// it ends at its iterate of smallest Merit() instead of its last one (the line search is
  /// non-monotone with line_search_memory > 1, and a cap can stop it after an uphill step). The
  /// merit rather than Violation(): it weighs every row, where the violation is the largest
  /// one. Problems that return false are never asked.
  virtual bool SupportsBestIterate() const { return false; }
  virtual void SaveBestIterate() {}
  virtual void RestoreBestIterate() {}
  /// Runs after the correction of outer iteration `outer_iteration`; returns true if it changed
  /// the iterate (then the loop evaluates it again). Default: nothing.
  virtual bool AfterCorrection(int outer_iteration) {
    (void)outer_iteration;
    return false;
  }
};

struct OuterLoopOptions {
  int max_num_outer_iterations = 4;  ///< in [1, 1000]: the cap.
  /// > 0: stop once Violation() is below it, and count the solve as unconverged if the cap comes
  /// first; 0: run every outer iteration (a fixed count; no convergence claim).
  double violation_tolerance = 0.0;
  /// Backtrack on the merit (see the design note); only for problems that support it.
  bool line_search = false;
  int max_num_halvings = 8;  ///< in [1, 30]: s >= 2^-max_num_halvings.
  /// in [1, 100]: a trial is accepted when its merit is sufficiently below the largest merit of
  /// the last `line_search_memory` iterates (Grippo, Lampariello and Lucidi 1986). 1 is the
  /// monotone Armijo rule; more lets a (quasi-)Newton iteration whose residual is not monotone go
  /// its way and still damps a correction that makes the residual grow past its recent values.
  int line_search_memory = 1;
  /// in [0, 1000]; with a tolerance and a line search, > 0 stops the loop (unconverged, with
  /// OuterLoopSummary::stalled) after this many outer iterations in a row whose line search
  /// found no trial of sufficient decrease: the iteration has stalled, and a caller that has
  /// something better to do with the time (a rod step that can split into substeps) does it
  /// sooner. 0: run to the cap. Not a scene key: callers set it for themselves.
  int max_consecutive_failed_line_searches = 0;
  /// OuterLoopSchema().Validate with no key prefix, and the range of the fields outside it.
  bool IsValid(std::string* error) const;
};

/// The declared fields: "outer_iterations", "constraint_tolerance" (the names scenes use; the
/// tolerance is on the nonlinear residual, the constraint violation of a projection),
/// "line_search", "line_search_halvings", "line_search_memory".
const OptionSchema<OuterLoopOptions>& OuterLoopSchema();

struct OuterLoopSummary {
  int num_outer_iterations = 0;  ///< Linear solves run.
  int num_inner_iterations = 0;  ///< Summed over the solves.
  std::vector<int> inner_iterations_per_outer;
  std::vector<double> rhs_norms;  ///< ||b_j|| of each solve.
  /// Violation() at x_0 .. x_{num_outer_iterations}: one entry per iterate, the last one final.
  std::vector<double> violations;
  double initial_violation = 0;
  double final_violation = 0;
  int num_failed_solves = 0;  ///< No usable x (nothing applied).
  int num_unconverged_solves = 0;
  /// Step halvings of the line search, and corrections for which no trial decreased the merit
  /// enough (the best trial was kept).
  int num_line_search_halvings = 0;
  int num_failed_line_searches = 0;
  /// True if the loop stopped early for OuterLoopOptions::max_consecutive_failed_line_searches.
  bool stalled = false;
  /// True if the final violation is below a tolerance > 0. With no tolerance, false.
  bool reached_violation_tolerance = false;
  /// The iterate the solve ended at (index into violations): the last one, or for an unconverged
  /// solve of a problem with SupportsBestIterate the one of smallest merit.
  int final_iterate = 0;
  /// Evaluate and Linearize.
  double linearize_seconds = 0;
  double guess_seconds = 0;
  /// Solver time (guess excluded) plus ApplyCorrection and the line search's trials.
  double solve_seconds = 0;
  SolveSummary last_solve;
};

/// Runs the loop; keeps the correction vectors between calls (no allocation once sizes repeat).
class OuterLoop {
 public:
  /// Calls stopping.Begin() first. Options must be valid (checked by the caller's IsValid).
  OuterLoopSummary Run(LinearizedProblem& problem, LinearSolver& solver, WarmStart& warm_start,
                       InnerStopping& stopping, const OuterLoopOptions& options);
  /// The correction of the last solve (before any line-search scaling).
  const Vector& last_correction() const { return correction_; }

 private:
  // Applies correction_ (or a fraction of it) by backtracking and evaluates the result.
  void ApplyWithLineSearch(LinearizedProblem& problem, int outer_iteration, double eta,
                           const OuterLoopOptions& options, OuterLoopSummary* summary);
  Vector correction_, scaled_;
  std::vector<double> recent_merits_;  // of the accepted iterates, for line_search_memory
};

}  // namespace warmstart
