// Nonlinear least squares over Ceres, in the same options/summary shape as the linear solvers, and
// warm-started through the same WarmStart interface (the guess is the initial parameter vector).
// The only part of the library that sees Ceres (target warmstart_ceres).
//
// Design note. The caller builds a ceres::Problem whose parameter blocks point into one contiguous
// parameter vector x (blocks may carry manifolds, e.g. quaternions); Solve runs Ceres from the
// current value of x and writes the result back into it. A warm start replaces the starting point
// only when it has an informed guess of the right size (WarmStart::HasInformedGuess) that passes
// the safeguard; otherwise the caller's default start stays, since zero is no sensible fallback for
// a nonlinear problem. Ceres's outcomes map to TerminationType: CONVERGENCE -> kConverged,
// NO_CONVERGENCE -> kMaxIterations, FAILURE and a non-finite final cost -> kNumericalFailure.
#pragma once

#include <ceres/problem.h>
#include <ceres/solver.h>

#include <string>

#include "warmstart/solve_summary.h"
#include "warmstart/types.h"
#include "warmstart/warm_start.h"

namespace warmstart {

enum class TrustRegionStrategy { kLevenbergMarquardt, kDogleg };
enum class NonlinearLinearSolver {
  kDenseQr,
  kDenseNormalCholesky,
  kSparseNormalCholesky,
  kIterativeSchur,
  kCgnr,
};

const char* TrustRegionStrategyToString(TrustRegionStrategy strategy);
bool ParseTrustRegionStrategy(const std::string& name, TrustRegionStrategy* strategy);
const char* NonlinearLinearSolverToString(NonlinearLinearSolver solver);
bool ParseNonlinearLinearSolver(const std::string& name, NonlinearLinearSolver* solver);

struct NonlinearLeastSquaresOptions {
  int max_num_iterations = 50;          ///< Trust-region iterations, >= 1.
  double function_tolerance = 1e-10;    ///< |dcost| / cost, in (0, 1).
  double gradient_tolerance = 1e-12;    ///< max-norm of the projected gradient, > 0.
  double parameter_tolerance = 1e-10;   ///< |dx| / (|x| + tol), > 0.
  TrustRegionStrategy trust_region = TrustRegionStrategy::kLevenbergMarquardt;
  NonlinearLinearSolver linear_solver = NonlinearLinearSolver::kSparseNormalCholesky;
  int num_threads = 1;                  ///< >= 1.
  bool IsValid(std::string* error) const;
};

struct NonlinearSolveSummary {
  TerminationType termination_type = TerminationType::kInvalidInput;
  std::string message;
  std::string solver;              ///< e.g. "ceres(levenberg_marquardt,sparse_normal_cholesky)".
  int num_iterations = -1;         ///< Successful + unsuccessful trust-region steps.
  int num_residual_evaluations = -1;
  int num_jacobian_evaluations = -1;
  double initial_cost = -1;        ///< 1/2 sum of squared residuals at the start.
  double final_cost = -1;
  double time_in_seconds = -1;     ///< Ceres's total time (guess excluded).
  std::string ceres_report;        ///< ceres::Solver::Summary::BriefReport().

  std::string warm_start;
  GuessStatus guess_status = GuessStatus::kNotUsed;
  double guess_time_in_seconds = -1;

  bool IsConverged() const { return termination_type == TerminationType::kConverged; }
  bool IsSolutionUsable() const {
    return termination_type == TerminationType::kConverged ||
           termination_type == TerminationType::kMaxIterations;
  }
  std::string BriefReport() const;
};

/// Runs Ceres on `problem` starting from *parameters, whose memory the problem's parameter blocks
/// point into; the solution is written there. Invalid options or a parameter vector with NaN give
/// kInvalidInput and change nothing.
NonlinearSolveSummary SolveNonlinearLeastSquares(const NonlinearLeastSquaresOptions& options,
                                                 ceres::Problem* problem, Vector* parameters);

/// As above, but first lets `warm_start` replace *parameters (its default value) by an informed
/// guess, and lets it observe the solution when usable. The warm start is called with a
/// size-only identity operator and a zero rhs: history-based guesses (previous, extrapolation)
/// are meaningful here; projection and energy scaling, which need the system matrix, are not.
NonlinearSolveSummary SolveNonlinearLeastSquaresWithWarmStart(
    const NonlinearLeastSquaresOptions& options, WarmStart& warm_start, ceres::Problem* problem,
    Vector* parameters);

}  // namespace warmstart
