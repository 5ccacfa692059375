// Unit tests of the classical warm starts' formulas: extrapolation orders and Fischer projection.
#include "warmstart/classical_warm_starts.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include "warmstart/test_problems.h"

namespace warmstart {
namespace {

TEST(ExtrapolationWarmStartTest, FirstOrderIsExactOnLinearSequences) {
  const auto system = testing::MakeRandomSpdSystem({.size = 8});
  SparseMatrixOperator op(system.matrix);
  const Vector a = Vector::LinSpaced(8, 0, 1), b = Vector::LinSpaced(8, 2, -1);
  ExtrapolationWarmStart warm_start(1);
  for (int k = 0; k < 3; ++k) warm_start.ObserveSolution(op, a, a + k * b);
  Vector guess;
  warm_start.PredictGuess(op, a, &guess);
  EXPECT_LE((guess - (a + 3 * b)).norm(), 1e-14 * (a + 3 * b).norm());
}

TEST(ExtrapolationWarmStartTest, SecondOrderIsExactOnQuadraticSequences) {
  const auto system = testing::MakeRandomSpdSystem({.size = 8});
  SparseMatrixOperator op(system.matrix);
  const Vector a = Vector::LinSpaced(8, 0, 1), b = Vector::LinSpaced(8, 2, -1),
               c = Vector::Constant(8, 0.3);
  auto x = [&](double k) -> Vector { return a + k * b + k * k * c; };
  ExtrapolationWarmStart warm_start(2);
  Vector guess;
  warm_start.ObserveSolution(op, a, x(0));
  warm_start.PredictGuess(op, a, &guess);
  EXPECT_EQ(guess, x(0)) << "with one solution observed it falls back to the previous one";
  warm_start.ObserveSolution(op, a, x(1));
  warm_start.ObserveSolution(op, a, x(2));
  warm_start.PredictGuess(op, a, &guess);
  EXPECT_LE((guess - x(3)).norm(), 1e-13 * x(3).norm());
}

TEST(ProjectionWarmStartTest, IsExactWhenTheSolutionLiesInTheSpan) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 10});
  SparseMatrixOperator op(matrix);
  const int n = static_cast<int>(matrix.rows());
  const Vector u = Vector::LinSpaced(n, -1, 1), v = Vector::LinSpaced(n, 1, 3).cwiseSqrt();
  ProjectionWarmStart warm_start(4);
  warm_start.ObserveSolution(op, u, u);
  warm_start.ObserveSolution(op, v, v);
  const Vector exact = 0.3 * u - 2.0 * v;
  const Vector rhs = matrix * exact;
  Vector guess;
  warm_start.PredictGuess(op, rhs, &guess);
  EXPECT_EQ(warm_start.last_basis_size(), 2);
  EXPECT_LE((guess - exact).norm(), 1e-8 * exact.norm());
}

TEST(ProjectionWarmStartTest, IsTheBestGuessInTheSpanInTheEnergyNorm) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 12, .seed = 4});
  SparseMatrixOperator op(matrix);
  const int n = static_cast<int>(matrix.rows());
  const Vector rhs = Vector::LinSpaced(n, -2, 1);
  const Vector exact = Matrix(matrix).llt().solve(rhs);
  ProjectionWarmStart warm_start(3);
  std::vector<Vector> stored;
  for (int k = 0; k < 3; ++k) {
    stored.push_back(exact + Vector::Random(n).cwiseProduct(exact) * 0.3 * (k + 1));
    warm_start.ObserveSolution(op, rhs, stored.back());
  }
  Vector guess;
  warm_start.PredictGuess(op, rhs, &guess);
  auto energy_error = [&](const Vector& x) { return std::sqrt((x - exact).dot(matrix * (x - exact))); };
  // The A-orthogonal projection beats every stored vector and every combination tried.
  for (const Vector& s : stored) EXPECT_LE(energy_error(guess), energy_error(s) * (1 + 1e-9));
  EXPECT_LE(energy_error(guess), energy_error(0.5 * (stored[0] + stored[2])) * (1 + 1e-9));
  EXPECT_LE(energy_error(guess), energy_error(Vector::Zero(n)) * (1 + 1e-9));
}

TEST(ProjectionWarmStartTest, DropsDependentDirections) {
  const auto system = testing::MakeRandomSpdSystem({.size = 20});
  SparseMatrixOperator op(system.matrix);
  ProjectionWarmStart warm_start(4);
  const Vector v = Vector::LinSpaced(20, 1, 2);
  warm_start.ObserveSolution(op, v, v);
  warm_start.ObserveSolution(op, v, 2.0 * v);
  warm_start.ObserveSolution(op, v, v);
  Vector guess;
  warm_start.PredictGuess(op, v, &guess);
  EXPECT_EQ(warm_start.last_basis_size(), 1);
  EXPECT_TRUE(guess.allFinite());
}

TEST(GalerkinCombinationWarmStartTest, IsNeverWorseInTheEnergyNormThanAnyMember) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 12, .seed = 5});
  SparseMatrixOperator op(matrix);
  const int n = static_cast<int>(matrix.rows());
  const Vector rhs = Vector::LinSpaced(n, -1, 2);
  const Vector exact = Matrix(matrix).llt().solve(rhs);
  PreviousSolutionWarmStart previous;
  ExtrapolationWarmStart extrapolation(1);
  GalerkinCombinationWarmStart combined({&previous, &extrapolation});
  EXPECT_EQ(combined.Name(), "galerkin(previous+extrapolation(1))");
  EXPECT_FALSE(combined.HasInformedGuess(n));
  Vector guess;
  combined.PredictGuess(op, rhs, &guess);  // no member knows anything yet: zero
  EXPECT_TRUE(guess.isZero(0.0));
  EXPECT_EQ(combined.last_basis_size(), 0);
  // Observations reach both members: two noisy solutions.
  combined.ObserveSolution(op, rhs, exact + 0.4 * Vector::Random(n).cwiseProduct(exact));
  combined.ObserveSolution(op, rhs, exact + 0.2 * Vector::Random(n).cwiseProduct(exact));
  EXPECT_TRUE(combined.HasInformedGuess(n));
  Vector previous_guess, extrapolation_guess;
  previous.PredictGuess(op, rhs, &previous_guess);
  extrapolation.PredictGuess(op, rhs, &extrapolation_guess);
  combined.PredictGuess(op, rhs, &guess);
  EXPECT_EQ(combined.last_basis_size(), 2);
  auto energy_error = [&](const Vector& x) { return std::sqrt((x - exact).dot(matrix * (x - exact))); };
  EXPECT_LE(energy_error(guess), energy_error(previous_guess) * (1 + 1e-9));
  EXPECT_LE(energy_error(guess), energy_error(extrapolation_guess) * (1 + 1e-9));
  EXPECT_LT(energy_error(guess), 0.99 * std::min(energy_error(previous_guess),
                                                 energy_error(extrapolation_guess)));
  combined.Reset();
  EXPECT_FALSE(previous.HasInformedGuess(n));
  EXPECT_FALSE(extrapolation.HasInformedGuess(n));
}

TEST(ClassicalWarmStartFactoryTest, ParsesNamesAndRejectsBadOptions) {
  WarmStartType type;
  for (const char* name : {"zero", "previous", "extrapolation", "projection"}) {
    ASSERT_TRUE(ParseWarmStartType(name, &type));
    EXPECT_STREQ(WarmStartTypeToString(type), name);
  }
  EXPECT_FALSE(ParseWarmStartType("learned", &type));
  std::string error;
  ClassicalWarmStartOptions options;
  options.type = WarmStartType::kProjection;
  options.projection_num_vectors = 0;
  EXPECT_EQ(CreateClassicalWarmStart(options, &error), nullptr);
  EXPECT_NE(error.find("projection_num_vectors"), std::string::npos);
  options.projection_num_vectors = 5;
  auto warm_start = CreateClassicalWarmStart(options, &error);
  ASSERT_NE(warm_start, nullptr);
  EXPECT_EQ(warm_start->Name(), "projection(5)");
}

TEST(OuterIterationWarmStartTest, EachOuterIterationKeepsItsOwnHistoryAndTheLastSlotServesLaterOnes) {
  const auto system = testing::MakeRandomSpdSystem({.size = 6});
  SparseMatrixOperator op(system.matrix);
  const Vector rhs = Vector::Ones(6);
  std::string error;
  ClassicalWarmStartOptions previous;
  previous.type = WarmStartType::kPrevious;
  std::unique_ptr<OuterIterationWarmStart> warm_start =
      CreateOuterIterationWarmStart(previous, 2, &error);
  ASSERT_NE(warm_start, nullptr) << error;
  EXPECT_EQ(warm_start->num_slots(), 2);
  EXPECT_EQ(warm_start->Name(), "previous");
  // One step of three outer iterations: slot 0 sees iteration 0, slot 1 iterations 1 and 2.
  for (int k = 0; k < 3; ++k) {
    warm_start->BeginOuterIteration(k);
    EXPECT_EQ(warm_start->current_slot(), std::min(k, 1));
    // Iteration 2 shares slot 1 with iteration 1, which has just been observed.
    EXPECT_EQ(warm_start->HasInformedGuess(6), k == 2) << k;
    warm_start->ObserveSolution(op, rhs, Vector::Constant(6, 10.0 + k));
  }
  // Next step: iteration 0 recalls iteration 0's solution, not the last one observed.
  Vector guess;
  warm_start->BeginOuterIteration(0);
  warm_start->PredictGuess(op, rhs, &guess);
  EXPECT_EQ(guess, Vector::Constant(6, 10.0));
  warm_start->BeginOuterIteration(5);
  warm_start->PredictGuess(op, rhs, &guess);
  EXPECT_EQ(guess, Vector::Constant(6, 12.0)) << "the last slot holds the last iteration's solution";
  warm_start->Reset();
  EXPECT_EQ(warm_start->current_slot(), 0);
  EXPECT_FALSE(warm_start->HasInformedGuess(6));
  EXPECT_EQ(CreateOuterIterationWarmStart({}, 0, &error), nullptr);
  EXPECT_NE(error.find("num_slots = 0"), std::string::npos) << error;
}

TEST(OuterIterationWarmStartTest, NameSaysWhichGuessServesWhichIteration) {
  std::vector<std::unique_ptr<WarmStart>> slots;
  slots.push_back(std::make_unique<PreviousSolutionWarmStart>());
  slots.push_back(std::make_unique<ZeroWarmStart>());
  slots.push_back(std::make_unique<ZeroWarmStart>());
  EXPECT_EQ(OuterIterationWarmStart(std::move(slots)).Name(), "previous, later zero");
  slots.clear();
  slots.push_back(std::make_unique<ZeroWarmStart>());
  slots.push_back(std::make_unique<PreviousSolutionWarmStart>());
  slots.push_back(std::make_unique<ExtrapolationWarmStart>(1));
  EXPECT_EQ(OuterIterationWarmStart(std::move(slots)).Name(),
            "zero, then previous, then extrapolation(1)");
}

}  // namespace
}  // namespace warmstart
