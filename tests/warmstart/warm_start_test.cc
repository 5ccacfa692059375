// Unit tests of the safeguard (size and finiteness checks, energy-optimal scaling) and of the
// predict-solve-observe pipeline.
#include "warmstart/warm_start.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <limits>
#include <random>

#include "warmstart/cholmod_solver.h"
#include "warmstart/classical_warm_starts.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/solve_with_warm_start.h"
#include "warmstart/test_problems.h"

namespace warmstart {
namespace {

// alpha is the exact minimiser over the line through 0 and x0, so the energy-error bounds hold up to
// rounding in the dot products (relative 1e-9 is generous for n = 150).
constexpr double kRoundingSlack = 1e-9;

double EnergyNorm(const SparseMatrix& matrix, const Vector& v) { return std::sqrt(v.dot(matrix * v)); }

/// A warm start that returns whatever it is told to, to exercise the safeguard.
class ScriptedWarmStart final : public WarmStart {
 public:
  Vector next;
  std::string Name() const override { return "scripted"; }

 protected:
  void DoPredictGuess(const LinearOperator&, const Vector&, Vector* guess) override {
    *guess = next;
  }
};

TEST(SafeguardTest, EnergyOptimalScalingNeverIncreasesTheEnergyError) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 25, .seed = 3});
  SparseMatrixOperator op(matrix);
  const int n = static_cast<int>(matrix.rows());
  const Vector rhs = Vector::LinSpaced(n, -1, 1);
  const Vector exact = Matrix(matrix).llt().solve(rhs);
  const double zero_error = EnergyNorm(matrix, exact);
  std::mt19937 rng(5);
  std::normal_distribution<double> normal;
  Vector work;
  for (int trial = 0; trial < 200; ++trial) {
    // Guesses from good (exact + small noise) to terrible (huge, wrong sign, pure noise).
    Vector noise(n);
    for (int i = 0; i < n; ++i) noise[i] = normal(rng) * std::abs(exact[i]);
    const double noise_level = std::pow(10.0, -3 + trial % 7);
    const double sign = trial % 3 == 0 ? -1.0 : 1.0;
    const double magnitude = std::pow(10.0, (trial % 5) - 2);
    Vector guess = sign * magnitude * exact + noise_level * noise;
    const double unscaled_error = EnergyNorm(matrix, guess - exact);
    const GuessReport report = ApplySafeguard({.energy_optimal_scaling = true}, op, rhs, &guess, &work);
    ASSERT_EQ(report.status, GuessStatus::kScaled);
    const double scaled_error = EnergyNorm(matrix, guess - exact);
    EXPECT_LE(scaled_error, zero_error * (1 + kRoundingSlack)) << "trial " << trial;
    EXPECT_LE(scaled_error, unscaled_error * (1 + kRoundingSlack)) << "trial " << trial;
  }
}

TEST(SafeguardTest, WrongSizeAndNonFiniteGuessesAreReplacedByZeroAndCounted) {
  const auto system = testing::MakeRandomSpdSystem({.size = 10});
  SparseMatrixOperator op(system.matrix);
  ScriptedWarmStart warm_start;
  Vector guess;
  warm_start.next = Vector::Ones(9);
  EXPECT_EQ(warm_start.PredictGuess(op, Vector::Ones(10), &guess).status,
            GuessStatus::kRejectedWrongSize);
  EXPECT_TRUE(guess.isZero(0.0));
  EXPECT_EQ(guess.size(), 10);
  warm_start.next = Vector::Ones(10);
  warm_start.next[4] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(warm_start.PredictGuess(op, Vector::Ones(10), &guess).status,
            GuessStatus::kRejectedNonFinite);
  EXPECT_TRUE(guess.isZero(0.0));
  warm_start.next = Vector::Ones(10);
  EXPECT_EQ(warm_start.PredictGuess(op, Vector::Ones(10), &guess).status, GuessStatus::kAccepted);
  EXPECT_EQ(guess, Vector::Ones(10));
  EXPECT_EQ(warm_start.num_predictions(), 3);
  EXPECT_EQ(warm_start.num_rejected_guesses(), 2);
}

TEST(SafeguardTest, NonPositiveEnergyWhileScalingFallsBackToZero) {
  SparseMatrix matrix(2, 2);
  matrix.insert(0, 0) = 1;
  matrix.insert(1, 1) = -1;  // indefinite: x0' A x0 = 0 for x0 = (1, 1)
  SparseMatrixOperator op(matrix, MatrixStructure::kGeneral);
  ScriptedWarmStart warm_start;
  warm_start.set_safeguard_options({.energy_optimal_scaling = true});
  warm_start.next = Vector::Ones(2);
  Vector guess;
  EXPECT_EQ(warm_start.PredictGuess(op, Vector::Ones(2), &guess).status,
            GuessStatus::kRejectedNonPositiveEnergy);
  EXPECT_TRUE(guess.isZero(0.0));
}

TEST(SolveWithWarmStartTest, SummaryNamesTheGuessAndItsCost) {
  const testing::ChainSystemSequence sequence({.num_joints = 20});
  ConjugateGradientSolver solver;
  PreviousSolutionWarmStart warm_start;
  SparseMatrix matrix;
  Vector rhs, x;
  for (int k = 0; k < 3; ++k) {
    sequence.System(k, &matrix, &rhs);
    SparseMatrixOperator op(matrix);
    const SolveSummary summary = SolveWithWarmStart(solver, warm_start, op, rhs, {}, &x);
    EXPECT_EQ(summary.warm_start, "previous");
    EXPECT_EQ(summary.guess_status, GuessStatus::kAccepted);
    EXPECT_GE(summary.guess_time_in_seconds, 0.0);
    EXPECT_NE(summary.BriefReport().find("previous"), std::string::npos);
    if (k > 0) {
      EXPECT_LT(summary.initial_residual_norm, summary.rhs_norm);
    }
  }
}

TEST(SolveWithWarmStartTest, InvalidInputLeavesXUntouched) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 5});
  SparseMatrixOperator op(matrix);
  ConjugateGradientSolver solver;
  PreviousSolutionWarmStart warm_start;
  warm_start.ObserveSolution(op, Vector::Ones(30), Vector::Constant(30, 3.0));
  Vector rhs = Vector::Ones(30);
  rhs[1] = std::numeric_limits<double>::quiet_NaN();
  Vector x = Vector::Constant(30, -1.0);
  const Vector before = x;
  const SolveSummary summary = SolveWithWarmStart(solver, warm_start, op, rhs, {}, &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_EQ(x, before);
}

TEST(SafeguardTest, RhsOfTheWrongSizeGivesARejectedZeroGuess) {
  const auto system = testing::MakeRandomSpdSystem({.size = 10});
  SparseMatrixOperator op(system.matrix);
  ScriptedWarmStart warm_start;
  warm_start.set_safeguard_options({.energy_optimal_scaling = true});
  warm_start.next = Vector::Ones(10);
  Vector guess;
  const GuessReport report = warm_start.PredictGuess(op, Vector::Ones(7), &guess);
  EXPECT_EQ(report.status, GuessStatus::kRejectedWrongSize);
  EXPECT_TRUE(guess.isZero(0.0));
  EXPECT_EQ(guess.size(), 10);
}

TEST(SolveWithWarmStartTest, DirectSolverSkipsThePrediction) {
  const auto system = testing::MakeRandomSpdSystem({.size = 15});
  SparseMatrixOperator op(system.matrix);
  CholmodSolver solver;
  ScriptedWarmStart warm_start;
  Vector x;
  const SolveSummary summary =
      SolveWithWarmStart(solver, warm_start, op, Vector::Ones(15), {}, &x);
  EXPECT_TRUE(summary.IsConverged());
  EXPECT_EQ(summary.guess_status, GuessStatus::kNotUsed);
  EXPECT_EQ(warm_start.num_predictions(), 0);
}

}  // namespace
}  // namespace warmstart
