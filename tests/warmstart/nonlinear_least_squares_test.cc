// Tests of the Ceres-based nonlinear least-squares solver and its warm starts.
#include "warmstart/nonlinear_least_squares.h"

#include <ceres/autodiff_cost_function.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "warmstart/classical_warm_starts.h"

namespace warmstart {
namespace {

// y = exp(m x + c) sampled without noise: the least-squares optimum has zero cost.
struct ExponentialResidual {
  double x, y;
  template <typename T>
  bool operator()(const T* const p, T* residual) const {
    residual[0] = y - exp(p[0] * x + p[1]);
    return true;
  }
};

struct NanResidual {
  template <typename T>
  bool operator()(const T* const p, T* residual) const {
    residual[0] = p[0] * std::numeric_limits<double>::quiet_NaN();
    return true;
  }
};

void BuildExponentialFit(double m, double c, Vector* parameters, ceres::Problem* problem) {
  for (int i = 0; i < 40; ++i) {
    const double x = 0.05 * i;
    problem->AddResidualBlock(
        new ceres::AutoDiffCostFunction<ExponentialResidual, 1, 2>(
            new ExponentialResidual{x, std::exp(m * x + c)}),
        nullptr, parameters->data());
  }
}

TEST(NonlinearLeastSquaresTest, FitsAnExponentialToItsExactParameters) {
  for (TrustRegionStrategy strategy :
       {TrustRegionStrategy::kLevenbergMarquardt, TrustRegionStrategy::kDogleg}) {
    for (NonlinearLinearSolver linear :
         {NonlinearLinearSolver::kDenseQr, NonlinearLinearSolver::kSparseNormalCholesky,
          NonlinearLinearSolver::kCgnr}) {
      if (strategy == TrustRegionStrategy::kDogleg && linear == NonlinearLinearSolver::kCgnr) {
        continue;  // rejected by IsValid (see BadOptionsAndInputsAreRejectedWithTheirNames)
      }
      Vector parameters = Vector::Zero(2);
      ceres::Problem problem;
      BuildExponentialFit(0.7, 0.2, &parameters, &problem);
      NonlinearLeastSquaresOptions options;
      options.trust_region = strategy;
      options.linear_solver = linear;
      options.max_num_iterations = 200;
      const NonlinearSolveSummary summary =
          SolveNonlinearLeastSquares(options, &problem, &parameters);
      ASSERT_TRUE(summary.IsConverged()) << summary.BriefReport() << "\n" << summary.ceres_report;
      // Exact data: the optimum is the generating parameters; 1e-6 is far above the solver's
      // tolerances (function 1e-10) mapped to parameter error through this well-posed fit.
      EXPECT_NEAR(parameters[0], 0.7, 1e-6) << summary.solver;
      EXPECT_NEAR(parameters[1], 0.2, 1e-6) << summary.solver;
      EXPECT_LT(summary.final_cost, 1e-12);
      EXPECT_GT(summary.initial_cost, summary.final_cost);
    }
  }
}

TEST(NonlinearLeastSquaresTest, PreviousSolutionSavesIterationsOnADriftingSequence) {
  NonlinearLeastSquaresOptions options;
  options.max_num_iterations = 200;
  PreviousSolutionWarmStart previous;
  ExtrapolationWarmStart extrapolation(1);
  int cold = 0, warm_previous = 0, warm_extrapolated = 0;
  Vector p_previous = Vector::Zero(2), p_extrapolated = Vector::Zero(2);
  for (int k = 0; k < 20; ++k) {
    const double m = 0.5 + 0.01 * k, c = -0.3 + 0.02 * k;  // slowly drifting truth
    Vector p_cold = Vector::Zero(2);  // the default start every time
    ceres::Problem cold_problem;
    BuildExponentialFit(m, c, &p_cold, &cold_problem);
    cold += SolveNonlinearLeastSquares(options, &cold_problem, &p_cold).num_iterations;

    p_previous.setZero();  // default start, replaced by the warm start when it has history
    ceres::Problem previous_problem;
    BuildExponentialFit(m, c, &p_previous, &previous_problem);
    const NonlinearSolveSummary summary = SolveNonlinearLeastSquaresWithWarmStart(
        options, previous, &previous_problem, &p_previous);
    ASSERT_TRUE(summary.IsConverged()) << summary.BriefReport();
    EXPECT_EQ(summary.guess_status, k == 0 ? GuessStatus::kNotUsed : GuessStatus::kAccepted);
    warm_previous += summary.num_iterations;

    p_extrapolated.setZero();
    ceres::Problem extrapolated_problem;
    BuildExponentialFit(m, c, &p_extrapolated, &extrapolated_problem);
    warm_extrapolated += SolveNonlinearLeastSquaresWithWarmStart(
                             options, extrapolation, &extrapolated_problem, &p_extrapolated)
                             .num_iterations;
  }
  // From the previous fit (parameters 0.01-0.02 off) LM needs 1-3 steps instead of ~5-10 from
  // zero; half is a loose bound.
  EXPECT_LT(2 * warm_previous, cold) << warm_previous << " vs " << cold;
  EXPECT_LE(warm_extrapolated, warm_previous);
}

TEST(NonlinearLeastSquaresTest, ProjectionWarmStartKeepsTheDefaultStart) {
  // Projection needs the system matrix; in parameter space its guess is exactly zero, which must
  // not replace an informed default start.
  ProjectionWarmStart projection(4);
  NonlinearLeastSquaresOptions options;
  options.max_num_iterations = 200;
  Vector parameters = Vector::Zero(2);
  ceres::Problem first;
  BuildExponentialFit(0.7, 0.2, &parameters, &first);
  ASSERT_TRUE(
      SolveNonlinearLeastSquaresWithWarmStart(options, projection, &first, &parameters)
          .IsConverged());
  Vector start(2);
  start << 0.7, 0.2;  // the exact optimum of the next problem
  parameters = start;
  ceres::Problem second;
  BuildExponentialFit(0.7, 0.2, &parameters, &second);
  const NonlinearSolveSummary summary =
      SolveNonlinearLeastSquaresWithWarmStart(options, projection, &second, &parameters);
  EXPECT_EQ(summary.guess_status, GuessStatus::kNotUsed);
  EXPECT_LT(summary.initial_cost, 1e-20) << summary.BriefReport();
}

TEST(NonlinearLeastSquaresTest, NanResidualIsAFailureNotAConvergence) {
  Vector parameters = Vector::Ones(1);
  ceres::Problem problem;
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<NanResidual, 1, 1>(new NanResidual),
                           nullptr, parameters.data());
  const NonlinearSolveSummary summary = SolveNonlinearLeastSquares({}, &problem, &parameters);
  EXPECT_EQ(summary.termination_type, TerminationType::kNumericalFailure) << summary.BriefReport();
  EXPECT_FALSE(summary.message.empty());
  EXPECT_TRUE(parameters.allFinite());
}

TEST(NonlinearLeastSquaresTest, BadOptionsAndInputsAreRejectedWithTheirNames) {
  NonlinearLeastSquaresOptions options;
  options.function_tolerance = 0;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("function_tolerance"), std::string::npos);
  NonlinearLeastSquaresOptions dogleg;
  dogleg.trust_region = TrustRegionStrategy::kDogleg;
  dogleg.linear_solver = NonlinearLinearSolver::kCgnr;
  EXPECT_FALSE(dogleg.IsValid(&error));
  EXPECT_NE(error.find("dogleg"), std::string::npos);
  Vector parameters = Vector::Zero(2);
  ceres::Problem problem;
  BuildExponentialFit(1, 0, &parameters, &problem);
  NonlinearSolveSummary summary = SolveNonlinearLeastSquares(options, &problem, &parameters);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("function_tolerance"), std::string::npos);
  parameters[0] = std::numeric_limits<double>::infinity();
  summary = SolveNonlinearLeastSquares({}, &problem, &parameters);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("NaN or inf"), std::string::npos);
  TrustRegionStrategy strategy;
  EXPECT_TRUE(ParseTrustRegionStrategy("dogleg", &strategy));
  EXPECT_FALSE(ParseTrustRegionStrategy("newton", &strategy));
  NonlinearLinearSolver linear;
  EXPECT_TRUE(ParseNonlinearLinearSolver("iterative_schur", &linear));
  EXPECT_FALSE(ParseNonlinearLinearSolver("qr", &linear));
}

}  // namespace
}  // namespace warmstart
