// The warm-start conformance suite: properties every WarmStart of the project must have.
// Instantiate it with a traits type providing:
//   static std::unique_ptr<warmstart::WarmStart> Make();
//   static constexpr bool kBeatsZeroOnSmoothSequences;  // assert fewer iterations than zero
// and optionally
//   static std::unique_ptr<warmstart::LinearSolver> MakeSolver();
// the solver the warm start is paired with (default Jacobi-CG), for pairings such as a guess with
// deflated CG's recycled space; the savings are then measured against zero with plain CG, and
//   static constexpr bool kCarriesHistoryByKey;  // default kBeatsZeroOnSmoothSequences
// false for a pairing whose savings do not come from solutions carried over by key (a recycled
// space describes the operator and is dropped when the rows change).
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "warmstart/classical_warm_starts.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/gauss_seidel.h"
#include "warmstart/solve_with_warm_start.h"
#include "warmstart/test_problems.h"
#include "warmstart/unknown_layout.h"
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

// The stopping rule of the suite's solves.
inline StoppingCriteria SuiteCriteria(double relative_tolerance = 1e-6) {
  return {5000, relative_tolerance, 0.0};
}

/// Runs `num_systems` systems of the smooth chain sequence and returns the total iterations.
inline int TotalIterations(LinearSolver& solver, const StoppingCriteria& criteria,
                           WarmStart& warm_start, int num_systems,
                           std::vector<SolveSummary>* summaries = nullptr) {
  const testing::ChainSystemSequence sequence(SequenceChain(), /*time_per_system=*/0.02);
  int total = 0;
  SparseMatrix matrix;
  Vector rhs, x;
  for (int k = 0; k < num_systems; ++k) {
    sequence.System(k, &matrix, &rhs);
    SparseMatrixOperator op(matrix);
    const SolveSummary summary = SolveWithWarmStart(solver, warm_start, op, rhs, criteria, &x);
    EXPECT_TRUE(summary.IsConverged()) << "system " << k << ": " << summary.BriefReport();
    total += summary.num_iterations;
    if (summaries != nullptr) summaries->push_back(summary);
  }
  return total;
}

/// A matrix operator whose unknowns are keyed blocks (for warm starts that carry values across
/// systems whose rows appear, vanish and move, as contacts do).
class KeyedMatrixOperator final : public LinearOperator {
 public:
  KeyedMatrixOperator(SparseMatrix matrix, UnknownLayout layout)
      : matrix_(std::move(matrix)), layout_(std::move(layout)) {}
  int rows() const override { return static_cast<int>(matrix_.rows()); }
  int cols() const override { return static_cast<int>(matrix_.cols()); }
  void Apply(const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> y) const override {
    y.noalias() = matrix_ * x;
  }
  bool Diagonal(Vector* diagonal) const override {
    *diagonal = matrix_.diagonal();
    return true;
  }
  const SparseMatrix* sparse_matrix() const override { return &matrix_; }
  const UnknownLayout* layout() const override { return &layout_; }

 private:
  SparseMatrix matrix_;
  UnknownLayout layout_;
};

/// A block-diagonal SPD system over keyed blocks: block `key` (sizes 1 to 3) has the same SPD
/// matrix and right-hand side in every system it appears in, wherever it sits, so its solution
/// is the same too: a warm start that follows the keys can guess it exactly.
struct KeyedSystem {
  std::unique_ptr<KeyedMatrixOperator> op;
  Vector rhs;
};
inline KeyedSystem MakeKeyedSystem(const std::vector<std::uint64_t>& keys) {
  UnknownLayout layout;
  std::vector<Eigen::Triplet<double, int>> triplets;
  std::vector<double> rhs;
  for (std::uint64_t key : keys) {
    const int size = 1 + static_cast<int>(key % 3);
    const int offset = layout.size();
    // The block of `key`: a fixed SPD matrix and right-hand side drawn from the key.
    std::srand(static_cast<unsigned>(key) * 7919u + 1u);
    const Matrix random = Matrix::Random(size, size);
    const Matrix block = random * random.transpose() + (1.0 + key % 5) * Matrix::Identity(size, size);
    for (int r = 0; r < size; ++r) {
      for (int c = 0; c < size; ++c) triplets.emplace_back(offset + r, offset + c, block(r, c));
      rhs.push_back(Vector::Random(1)[0] + 2.0);
    }
    layout.AppendBlock(key, size);
  }
  const int n = layout.size();
  SparseMatrix matrix(n, n);
  matrix.setFromTriplets(triplets.begin(), triplets.end());
  matrix.makeCompressed();
  KeyedSystem system;
  system.rhs = Eigen::Map<const Vector>(rhs.data(), n);
  system.op = std::make_unique<KeyedMatrixOperator>(std::move(matrix), std::move(layout));
  return system;
}

/// The traits' solver, or Jacobi-CG.
template <typename Traits>
std::unique_ptr<LinearSolver> MakePairedSolver() {
  if constexpr (requires { Traits::MakeSolver(); }) {
    return Traits::MakeSolver();
  } else {
    return std::make_unique<ConjugateGradientSolver>();
  }
}

template <typename Traits>
constexpr bool CarriesHistoryByKey() {
  if constexpr (requires { Traits::kCarriesHistoryByKey; }) {
    return Traits::kCarriesHistoryByKey;
  } else {
    return Traits::kBeatsZeroOnSmoothSequences;
  }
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
  ConjugateGradientSolver cg;
  GaussSeidelSolver gs;
  const auto paired = MakePairedSolver<TypeParam>();
  for (LinearSolver* solver : std::vector<LinearSolver*>{&cg, &gs, paired.get()}) {
    auto warm_start = TypeParam::Make();
    const auto system = testing::MakeRandomSpdSystem({.size = 60, .scale_spread = 10, .seed = 4});
    SparseMatrixOperator op(system.matrix);
    for (int k = 0; k < 12; ++k) {
      const Vector rhs = Vector::LinSpaced(60, -1.0, 1.0) * ((k % 2 == 0) ? 1.0 : -1e3) +
                         Vector::Constant(60, k);
      Vector x;
      const SolveSummary summary =
          SolveWithWarmStart(*solver, *warm_start, op, rhs, SuiteCriteria(1e-8), &x);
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
  const auto solver_a = MakePairedSolver<TypeParam>(), solver_b = MakePairedSolver<TypeParam>();
  std::vector<SolveSummary> summaries_a, summaries_b;
  TotalIterations(*solver_a, SuiteCriteria(), *a, 6, &summaries_a);
  TotalIterations(*solver_b, SuiteCriteria(), *b, 6, &summaries_b);
  for (size_t k = 0; k < summaries_a.size(); ++k) {
    EXPECT_EQ(summaries_a[k].num_iterations, summaries_b[k].num_iterations);
    EXPECT_EQ(summaries_a[k].initial_residual_norm, summaries_b[k].initial_residual_norm);
  }
}

TYPED_TEST_P(WarmStartConformanceTest, SavesIterationsOnASlowlyVaryingSequence) {
  if (!TypeParam::kBeatsZeroOnSmoothSequences) GTEST_SKIP() << "the baseline itself";
  constexpr int kNumSystems = 40;
  ConjugateGradientSolver solver_zero;
  const auto solver_warm = MakePairedSolver<TypeParam>();
  ZeroWarmStart zero;
  auto warm_start = TypeParam::Make();
  const int zero_iterations = TotalIterations(solver_zero, SuiteCriteria(1e-8), zero, kNumSystems);
  const int warm_iterations =
      TotalIterations(*solver_warm, SuiteCriteria(1e-8), *warm_start, kNumSystems);
  this->RecordProperty("zero_iterations", zero_iterations);
  this->RecordProperty("warm_iterations", warm_iterations);
  EXPECT_LE(warm_iterations, (1.0 - kMinimumIterationSaving) * zero_iterations)
      << warm_start->Name() << ": " << warm_iterations << " vs zero " << zero_iterations;
}

TYPED_TEST_P(WarmStartConformanceTest, KeyedRowsThatAppearVanishAndMoveGiveUsableGuesses) {
  // Rows added, removed and reordered between systems (contacts coming and going): every guess
  // is finite, of the current size, and the solve converges from it.
  const std::vector<std::vector<std::uint64_t>> sequence = {
      {10, 11, 12, 13, 14, 15, 16, 17},
      {10, 11, 12, 13, 14, 15, 16, 17},
      {17, 12, 10, 30, 14, 11, 16},      // reordered, 13 and 15 gone, 30 new
      {30, 31, 10, 11, 12, 14, 16, 17},  // 31 new
      {40, 41}};                         // nothing in common
  auto warm_start = TypeParam::Make();
  const auto solver = MakePairedSolver<TypeParam>();
  for (size_t k = 0; k < sequence.size(); ++k) {
    const KeyedSystem system = MakeKeyedSystem(sequence[k]);
    Vector x;
    const SolveSummary summary =
        SolveWithWarmStart(*solver, *warm_start, *system.op, system.rhs, SuiteCriteria(1e-10), &x);
    ASSERT_EQ(x.size(), system.rhs.size()) << "system " << k;
    EXPECT_TRUE(summary.IsConverged()) << "system " << k << ": " << summary.BriefReport();
    EXPECT_FALSE(IsRejected(summary.guess_status)) << "system " << k << ": " << summary.BriefReport();
  }
}

TYPED_TEST_P(WarmStartConformanceTest, GarbageGuessesForKeyedRowsAreCaughtByTheSafeguard) {
  // A history with NaN in one block is never observed; a wrong-sized history never reaches the
  // solver: the safeguard returns a finite guess of the current size whatever was seen.
  auto warm_start = TypeParam::Make();
  const KeyedSystem first = MakeKeyedSystem({1, 2, 3});
  Vector bad = Vector::Ones(first.rhs.size());
  bad[1] = std::numeric_limits<double>::infinity();
  warm_start->ObserveSolution(*first.op, first.rhs, bad);
  EXPECT_EQ(warm_start->num_ignored_observations(), 1);
  warm_start->ObserveSolution(*first.op, first.rhs, Vector::Constant(first.rhs.size(), 1e300));
  const KeyedSystem second = MakeKeyedSystem({3, 2, 9});
  Vector guess;
  warm_start->PredictGuess(*second.op, second.rhs, &guess);
  EXPECT_EQ(guess.size(), second.rhs.size());
  EXPECT_TRUE(guess.allFinite());
}

TYPED_TEST_P(WarmStartConformanceTest, KeyedHistorySavesIterationsWhenRowsMove) {
  if (!CarriesHistoryByKey<TypeParam>()) GTEST_SKIP() << "keeps no solutions by key";
  // The same blocks in a new order with one new block: the blocks that moved keep their solution,
  // so a history-based guess carried over by key must beat the zero guess.
  const KeyedSystem before = MakeKeyedSystem({20, 21, 22, 23, 24, 25, 26, 27, 28, 29});
  const KeyedSystem after = MakeKeyedSystem({29, 27, 25, 23, 21, 20, 22, 24, 26, 28, 50});
  ConjugateGradientSolver cg;
  ZeroWarmStart zero;
  auto warm_start = TypeParam::Make();
  Vector x;
  for (int repeat = 0; repeat < 3; ++repeat) {
    x.resize(0);
    SolveWithWarmStart(cg, *warm_start, *before.op, before.rhs, SuiteCriteria(1e-10), &x);
  }
  Vector x_warm, x_zero;
  const SolveSummary warm =
      SolveWithWarmStart(cg, *warm_start, *after.op, after.rhs, SuiteCriteria(1e-10), &x_warm);
  const SolveSummary cold =
      SolveWithWarmStart(cg, zero, *after.op, after.rhs, SuiteCriteria(1e-10), &x_zero);
  ASSERT_TRUE(warm.IsConverged() && cold.IsConverged());
  EXPECT_LT(warm.initial_residual_norm, 0.5 * cold.initial_residual_norm) << warm.BriefReport();
  EXPECT_LT(warm.num_iterations, cold.num_iterations) << warm.BriefReport();
}

REGISTER_TYPED_TEST_SUITE_P(WarmStartConformanceTest, FirstGuessIsFiniteAndOfTheRightSize,
                            KeyedRowsThatAppearVanishAndMoveGiveUsableGuesses,
                            GarbageGuessesForKeyedRowsAreCaughtByTheSafeguard,
                            KeyedHistorySavesIterationsWhenRowsMove,
                            GuessHasTheSizeOfTheCurrentSystemAfterASizeChange,
                            NonFiniteObservationIsIgnored, NeverMakesTheSolveFail,
                            ResetGivesTheGuessOfAFreshInstance,
                            SameHistoryGivesBitIdenticalGuesses,
                            SavesIterationsOnASlowlyVaryingSequence);

}  // namespace warmstart::conformance
