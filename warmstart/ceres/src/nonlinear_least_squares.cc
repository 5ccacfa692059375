// Ceres-based nonlinear least squares with the library's options/summary shape and warm starts.
#include "warmstart/nonlinear_least_squares.h"

#include "warmstart/enum_names.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace warmstart {
namespace {

ceres::LinearSolverType ToCeres(NonlinearLinearSolver solver) {
  switch (solver) {
    case NonlinearLinearSolver::kDenseQr: return ceres::DENSE_QR;
    case NonlinearLinearSolver::kDenseNormalCholesky: return ceres::DENSE_NORMAL_CHOLESKY;
    case NonlinearLinearSolver::kSparseNormalCholesky: return ceres::SPARSE_NORMAL_CHOLESKY;
    case NonlinearLinearSolver::kIterativeSchur: return ceres::ITERATIVE_SCHUR;
    case NonlinearLinearSolver::kCgnr: return ceres::CGNR;
  }
  return ceres::SPARSE_NORMAL_CHOLESKY;
}

/// The identity on R^n: lets history-based warm starts see the size of the parameter vector.
class ParameterSpaceOperator final : public LinearOperator {
 public:
  explicit ParameterSpaceOperator(int size) : size_(size) {}
  int rows() const override { return size_; }
  int cols() const override { return size_; }
  MatrixStructure structure() const override { return MatrixStructure::kGeneral; }
  void Apply(const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> y) const override { y = x; }

 private:
  int size_;
};

}  // namespace

const char* TrustRegionStrategyToString(TrustRegionStrategy strategy) {
  return strategy == TrustRegionStrategy::kDogleg ? "dogleg" : "levenberg_marquardt";
}

bool ParseTrustRegionStrategy(const std::string& name, TrustRegionStrategy* strategy) {
  return ParseEnumName(name, {TrustRegionStrategy::kLevenbergMarquardt, TrustRegionStrategy::kDogleg},
                       TrustRegionStrategyToString, strategy);
}

const char* NonlinearLinearSolverToString(NonlinearLinearSolver solver) {
  switch (solver) {
    case NonlinearLinearSolver::kDenseQr: return "dense_qr";
    case NonlinearLinearSolver::kDenseNormalCholesky: return "dense_normal_cholesky";
    case NonlinearLinearSolver::kSparseNormalCholesky: return "sparse_normal_cholesky";
    case NonlinearLinearSolver::kIterativeSchur: return "iterative_schur";
    case NonlinearLinearSolver::kCgnr: return "cgnr";
  }
  return "unknown";
}

bool ParseNonlinearLinearSolver(const std::string& name, NonlinearLinearSolver* solver) {
  return ParseEnumName(name,
                       {NonlinearLinearSolver::kDenseQr, NonlinearLinearSolver::kDenseNormalCholesky,
                        NonlinearLinearSolver::kSparseNormalCholesky,
                        NonlinearLinearSolver::kIterativeSchur, NonlinearLinearSolver::kCgnr},
                       NonlinearLinearSolverToString, solver);
}

bool NonlinearLeastSquaresOptions::IsValid(std::string* error) const {
  std::ostringstream out;
  if (max_num_iterations < 1) {
    out << "max_num_iterations = " << max_num_iterations << " must be >= 1";
  } else if (!(function_tolerance > 0.0 && function_tolerance < 1.0)) {
    out << "function_tolerance = " << function_tolerance << " must be in (0, 1)";
  } else if (!(gradient_tolerance > 0.0) || !std::isfinite(gradient_tolerance)) {
    out << "gradient_tolerance = " << gradient_tolerance << " must be finite and > 0";
  } else if (!(parameter_tolerance > 0.0) || !std::isfinite(parameter_tolerance)) {
    out << "parameter_tolerance = " << parameter_tolerance << " must be finite and > 0";
  } else if (trust_region == TrustRegionStrategy::kDogleg &&
             (linear_solver == NonlinearLinearSolver::kCgnr ||
              linear_solver == NonlinearLinearSolver::kIterativeSchur)) {
    out << "trust_region = dogleg needs a factorisation-based linear_solver (dense_qr, "
           "dense_normal_cholesky, sparse_normal_cholesky), not "
        << NonlinearLinearSolverToString(linear_solver);
  } else if (num_threads < 1) {
    out << "num_threads = " << num_threads << " must be >= 1";
  } else {
    return true;
  }
  if (error != nullptr) *error = out.str();
  return false;
}

std::string NonlinearSolveSummary::BriefReport() const {
  char buffer[512];
  std::snprintf(buffer, sizeof(buffer),
                "%s: %s after %d iterations, cost %.6e -> %.6e, %.3e s", solver.c_str(),
                TerminationTypeToString(termination_type), num_iterations, initial_cost,
                final_cost, time_in_seconds);
  std::string report = buffer;
  if (!warm_start.empty()) {
    report += "; guess " + warm_start + " (" + GuessStatusToString(guess_status) + ")";
  }
  if (!message.empty()) report += "; " + message;
  return report;
}

NonlinearSolveSummary SolveNonlinearLeastSquares(const NonlinearLeastSquaresOptions& options,
                                                 ceres::Problem* problem, Vector* parameters) {
  NonlinearSolveSummary summary;
  summary.solver = std::string("ceres(") + TrustRegionStrategyToString(options.trust_region) +
                   "," + NonlinearLinearSolverToString(options.linear_solver) + ")";
  std::string error;
  if (!options.IsValid(&error)) {
    summary.message = "invalid options: " + error;
    return summary;
  }
  if (problem == nullptr || parameters == nullptr) {
    summary.message = "problem and parameters must not be null";
    return summary;
  }
  if (!parameters->allFinite()) {
    summary.message = "initial parameters contain NaN or inf";
    return summary;
  }
  ceres::Solver::Options ceres_options;
  ceres_options.minimizer_type = ceres::TRUST_REGION;
  ceres_options.trust_region_strategy_type = options.trust_region == TrustRegionStrategy::kDogleg
                                                 ? ceres::DOGLEG
                                                 : ceres::LEVENBERG_MARQUARDT;
  ceres_options.linear_solver_type = ToCeres(options.linear_solver);
  ceres_options.max_num_iterations = options.max_num_iterations;
  ceres_options.function_tolerance = options.function_tolerance;
  ceres_options.gradient_tolerance = options.gradient_tolerance;
  ceres_options.parameter_tolerance = options.parameter_tolerance;
  ceres_options.num_threads = options.num_threads;
  ceres_options.logging_type = ceres::SILENT;
  if (std::string ceres_error; !ceres_options.IsValid(&ceres_error)) {
    summary.message = "invalid Ceres options: " + ceres_error;
    return summary;
  }
  const Vector start = *parameters;
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(ceres_options, problem, &ceres_summary);

  summary.num_iterations = ceres_summary.num_successful_steps + ceres_summary.num_unsuccessful_steps;
  summary.num_residual_evaluations = ceres_summary.num_residual_evaluations;
  summary.num_jacobian_evaluations = ceres_summary.num_jacobian_evaluations;
  summary.initial_cost = ceres_summary.initial_cost;
  summary.final_cost = ceres_summary.final_cost;
  summary.time_in_seconds = ceres_summary.total_time_in_seconds;
  summary.ceres_report = ceres_summary.BriefReport();
  summary.message = ceres_summary.message;
  if (!parameters->allFinite() || !std::isfinite(ceres_summary.final_cost)) {
    *parameters = start;
    summary.termination_type = TerminationType::kNumericalFailure;
    summary.message = "non-finite cost or parameters (" + ceres_summary.message +
                      "); parameters reset to the start";
    return summary;
  }
  switch (ceres_summary.termination_type) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS:
      summary.termination_type = TerminationType::kConverged;
      break;
    case ceres::NO_CONVERGENCE:
      summary.termination_type = TerminationType::kMaxIterations;
      break;
    case ceres::FAILURE:
    case ceres::USER_FAILURE:
      summary.termination_type = TerminationType::kNumericalFailure;
      break;
  }
  return summary;
}

NonlinearSolveSummary SolveNonlinearLeastSquaresWithWarmStart(
    const NonlinearLeastSquaresOptions& options, WarmStart& warm_start, ceres::Problem* problem,
    Vector* parameters) {
  const int n = static_cast<int>(parameters->size());
  const ParameterSpaceOperator op(n);
  const Vector zero = Vector::Zero(n);
  GuessStatus status = GuessStatus::kNotUsed;
  const Vector original = *parameters;
  const auto start = std::chrono::steady_clock::now();
  if (warm_start.HasInformedGuess(n)) {
    Vector guess;
    const GuessReport report = warm_start.PredictGuess(op, zero, &guess);
    // Energy scaling against the zero rhs would scale every guess to zero: treat it as rejected.
    status = report.status == GuessStatus::kScaled ? GuessStatus::kRejectedNonPositiveEnergy
                                                   : report.status;
    // Guesses that need the system (projection: sum u_j (u_j' b) with b = 0) come out exactly
    // zero here; zero is no informed guess for a nonlinear problem, so the default start stays.
    if (!IsRejected(status) && guess.isZero(0.0)) status = GuessStatus::kNotUsed;
    if (!IsRejected(status) && status != GuessStatus::kNotUsed) *parameters = guess;
  }
  const double guess_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  NonlinearSolveSummary summary = SolveNonlinearLeastSquares(options, problem, parameters);
  if (summary.termination_type == TerminationType::kInvalidInput) *parameters = original;
  summary.warm_start = warm_start.Name();
  summary.guess_status = status;
  summary.guess_time_in_seconds = guess_seconds;
  if (summary.IsSolutionUsable()) warm_start.ObserveSolution(op, zero, *parameters);
  return summary;
}

}  // namespace warmstart
