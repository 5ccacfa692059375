// The warm-start conformance suite: properties every WarmStart of the project must have.
// Instantiate it with a traits type providing:
//   static std::unique_ptr<warmstart::WarmStart> Make();
//   static constexpr bool kBeatsZeroOnSmoothSequences;  // assert fewer iterations than zero
#pragma once

#include <gtest/gtest.h>

#include <limits>
#include <memory>
#include <vector>

#include "warmstart/classical_warm_starts.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/gauss_seidel.h"
#include "warmstart/solve_with_warm_start.h"
#include "warmstart/test_problems.h"
#include "warmstart/warm_start.h"

namespace warmstart::conformance {

// A warm start that knows the smooth history of a slowly varying sequence must save at least this
// fraction of the zero guess's CG iterations. Measured savings on the sequence below are 25-60%
// (docs/warmstart.md); 10% leaves room for platform differences while still failing a warm start
// that is no better than zero.
constexpr double kMinimumIterationSaving = 0.10;

inline testing::RigidBodyChainOptions SequenceChain() {
  return {.num_joints = 30, .max_bend_angle = 0.4, .seed = 17};
}

/// Runs `num_systems` systems of the smooth chain sequence and returns the total iterations.
inline int TotalIterations(LinearSolver& solver, WarmStart& warm_start, int num_systems,
                           std::vector<SolveSummary>* summaries = nullptr) {
  const testing::ChainSystemSequence sequence(SequenceChain(), /*time_per_system=*/0.02);
  int total = 0;
  SparseMatrix matrix;
  Vector rhs, x;
  for (int k = 0; k < num_systems; ++k) {
    sequence.System(k, &matrix, &rhs);
    SparseMatrixOperator op(matrix);
    const SolveSummary summary = SolveWithWarmStart(solver, warm_start, op, rhs, &x);
    EXPECT_TRUE(summary.IsConverged()) << "system " << k << ": " << summary.BriefReport();
    total += summary.num_iterations;
    if (summaries != nullptr) summaries->push_back(summary);
  }
  return total;
}

template <typename Traits>
class WarmStartConformanceTest : public ::testing::Test {};
TYPED_TEST_SUITE_P(WarmStartConformanceTest);

TYPED_TEST_P(WarmStartConformanceTest, FirstGuessIsFiniteAndOfTheRightSize) {
  const auto system = testing::MakeRandomSpdSystem({.size = 25, .seed = 1});
  SparseMatrixOperator op(system.matrix);
  auto warm_start = TypeParam::Make();
  Vector guess(3);  // deliberately the wrong size on entry
  warm_start->PredictGuess(op, Vector::Ones(25), &guess);
  EXPECT_EQ(guess.size(), 25);
  EXPECT_TRUE(guess.allFinite());
}

TYPED_TEST_P(WarmStartConformanceTest, GuessHasTheSizeOfTheCurrentSystemAfterASizeChange) {
  auto warm_start = TypeParam::Make();
  for (int size : {40, 40, 40, 70, 70, 12}) {
    const auto system = testing::MakeRandomSpdSystem({.size = size, .seed = 2u + size});
    SparseMatrixOperator op(system.matrix);
    const Vector rhs = Vector::Ones(size);
    Vector guess;
    warm_start->PredictGuess(op, rhs, &guess);
    ASSERT_EQ(guess.size(), size);
    EXPECT_TRUE(guess.allFinite());
    warm_start->ObserveSolution(op, rhs, Vector::Constant(size, 0.5));
  }
}

TYPED_TEST_P(WarmStartConformanceTest, NonFiniteObservationIsIgnored) {
  const auto system = testing::MakeRandomSpdSystem({.size = 20, .seed = 3});
  SparseMatrixOperator op(system.matrix);
  auto warm_start = TypeParam::Make();
  Vector bad = Vector::Ones(20);
  bad[2] = std::numeric_limits<double>::quiet_NaN();
  warm_start->ObserveSolution(op, Vector::Ones(20), bad);
  EXPECT_EQ(warm_start->num_ignored_observations(), 1);
  Vector guess;
  warm_start->PredictGuess(op, Vector::Ones(20), &guess);
  EXPECT_TRUE(guess.allFinite());
}

TYPED_TEST_P(WarmStartConformanceTest, NeverMakesTheSolveFail) {
  // Systems whose solutions jump (sign flips, scale changes): history-based guesses are bad here,
  // which may cost iterations but never convergence.
  ConjugateGradientOptions cg_options;
  cg_options.relative_tolerance = 1e-8;
  ConjugateGradientSolver cg(cg_options);
  GaussSeidelOptions gs_options;
  gs_options.relative_tolerance = 1e-8;
  gs_options.max_num_iterations = 5000;
  GaussSeidelSolver gs(gs_options);
  for (LinearSolver* solver : std::vector<LinearSolver*>{&cg, &gs}) {
    auto warm_start = TypeParam::Make();
    const auto system = testing::MakeRandomSpdSystem({.size = 60, .scale_spread = 10, .seed = 4});
    SparseMatrixOperator op(system.matrix);
    for (int k = 0; k < 12; ++k) {
      const Vector rhs = Vector::LinSpaced(60, -1.0, 1.0) * ((k % 2 == 0) ? 1.0 : -1e3) +
                         Vector::Constant(60, k);
      Vector x;
      const SolveSummary summary = SolveWithWarmStart(*solver, *warm_start, op, rhs, &x);
      EXPECT_TRUE(summary.IsConverged()) << solver->Name() << ", system " << k << ": "
                                         << summary.BriefReport();
      EXPECT_LE((rhs - system.matrix * x).norm(), summary.tolerance * (1 + 1e-6));
    }
  }
}

TYPED_TEST_P(WarmStartConformanceTest, ResetGivesTheGuessOfAFreshInstance) {
  const auto system = testing::MakeRandomSpdSystem({.size = 30, .seed = 5});
  SparseMatrixOperator op(system.matrix);
  const Vector rhs = Vector::LinSpaced(30, 0.0, 1.0);
  auto used = TypeParam::Make();
  for (int k = 1; k <= 4; ++k) used->ObserveSolution(op, rhs, Vector::Constant(30, k));
  used->Reset();
  auto fresh = TypeParam::Make();
  Vector guess_used, guess_fresh;
  used->PredictGuess(op, rhs, &guess_used);
  fresh->PredictGuess(op, rhs, &guess_fresh);
  EXPECT_EQ(guess_used, guess_fresh);
}

TYPED_TEST_P(WarmStartConformanceTest, SameHistoryGivesBitIdenticalGuesses) {
  auto a = TypeParam::Make();
  auto b = TypeParam::Make();
  ConjugateGradientSolver cg_a, cg_b;
  std::vector<SolveSummary> summaries_a, summaries_b;
  TotalIterations(cg_a, *a, 6, &summaries_a);
  TotalIterations(cg_b, *b, 6, &summaries_b);
  for (size_t k = 0; k < summaries_a.size(); ++k) {
    EXPECT_EQ(summaries_a[k].num_iterations, summaries_b[k].num_iterations);
    EXPECT_EQ(summaries_a[k].initial_residual_norm, summaries_b[k].initial_residual_norm);
  }
}

TYPED_TEST_P(WarmStartConformanceTest, SavesIterationsOnASlowlyVaryingSequence) {
  if (!TypeParam::kBeatsZeroOnSmoothSequences) GTEST_SKIP() << "the baseline itself";
  constexpr int kNumSystems = 40;
  ConjugateGradientOptions options;
  options.relative_tolerance = 1e-8;
  ConjugateGradientSolver solver_zero(options), solver_warm(options);
  ZeroWarmStart zero;
  auto warm_start = TypeParam::Make();
  const int zero_iterations = TotalIterations(solver_zero, zero, kNumSystems);
  const int warm_iterations = TotalIterations(solver_warm, *warm_start, kNumSystems);
  this->RecordProperty("zero_iterations", zero_iterations);
  this->RecordProperty("warm_iterations", warm_iterations);
  EXPECT_LE(warm_iterations, (1.0 - kMinimumIterationSaving) * zero_iterations)
      << warm_start->Name() << ": " << warm_iterations << " vs zero " << zero_iterations;
}

REGISTER_TYPED_TEST_SUITE_P(WarmStartConformanceTest, FirstGuessIsFiniteAndOfTheRightSize,
                            GuessHasTheSizeOfTheCurrentSystemAfterASizeChange,
                            NonFiniteObservationIsIgnored, NeverMakesTheSolveFail,
                            ResetGivesTheGuessOfAFreshInstance,
                            SameHistoryGivesBitIdenticalGuesses,
                            SavesIterationsOnASlowlyVaryingSequence);

}  // namespace warmstart::conformance
