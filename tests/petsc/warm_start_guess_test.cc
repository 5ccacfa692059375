// The KSPGuess type "warmstart": the warm-start conformance cases that PETSc can express (keyed
// layouts have no PETSc counterpart), its options, the safeguard, the learned callback's local
// rows, and the same iteration counts on one and two ranks. Run under mpiexec -n 1 and -n 2.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "petsc_test_systems.h"
#include "warmstart/test_problems.h"
#include "warmstart_petsc/galerkin_projection.h"
#include "warmstart_petsc/warm_start_guess.h"

namespace warmstart::petsc {
namespace {

using testing::ToPetscMatrix;
using testing::ToPetscVector;

// Savings a warm start must reach on the smooth chain sequence, as in the library's conformance
// suite (tests/conformance/warm_start_conformance.h, kMinimumIterationSaving): 10% of the zero
// guess's iterations, well below the measured savings, still failing a guess no better than zero.
constexpr double kMinimumIterationSaving = 0.10;
// The true residual of a converged solve may exceed the tolerance CG's recursive residual met by
// the rounding of the recurrence; 1e-6 relative is far above that and far below a failure.
constexpr double kResidualSlack = 1e-6;

// The learned guess of the parameterised tests: Jacobi, b_i / A_ii on each rank's rows.
bool JacobiGuess(const LocalRows& rows, PetscScalar* guess, std::string*) {
  Vec diagonal = nullptr;
  MatCreateVecs(rows.op, &diagonal, nullptr);
  MatGetDiagonal(rows.op, diagonal);
  const PetscScalar* d = nullptr;
  VecGetArrayRead(diagonal, &d);
  for (PetscInt i = 0; i < rows.num_local_rows; ++i) guess[i] = rows.rhs[i] / d[i];
  VecRestoreArrayRead(diagonal, &d);
  VecDestroy(&diagonal);
  return true;
}

KSP MakeSolver(MPI_Comm comm, GuessType type, KSPGuess* guess_out = nullptr,
               double relative_tolerance = 1e-8) {
  KSP ksp = testing::MakeConjugateGradient(comm, relative_tolerance);
  KSPGuess guess = nullptr;
  GuessOptions options;
  options.type = type;
  UseWarmStartGuess(ksp, options, &guess);
  if (type == GuessType::kLearned) SetLearnedGuessCallback(guess, JacobiGuess);
  if (guess_out != nullptr) *guess_out = guess;
  return ksp;
}

struct SequenceResult {
  std::vector<PetscInt> iterations;
  std::vector<double> residuals;
  int total = 0;
  bool all_converged = true;
};

// Solves `num_systems` systems of the library's smooth chain sequence (the conformance suite's)
// with `ksp`, each with a new matrix, as a simulation's time steps.
SequenceResult RunChainSequence(MPI_Comm comm, KSP ksp, int num_systems) {
  const warmstart::testing::ChainSystemSequence sequence(
      {.num_joints = 30, .max_bend_angle = 0.4, .seed = 17}, 0.02);
  SequenceResult result;
  SparseMatrix matrix;
  Vector rhs;
  for (int k = 0; k < num_systems; ++k) {
    sequence.System(k, &matrix, &rhs);
    testing::DistributedSystem petsc_system(comm, matrix, rhs);
    Mat a = petsc_system.a;
    Vec b = petsc_system.b, x = petsc_system.x;
    const testing::SolveRecord record = testing::Solve(ksp, a, b, x);
    result.iterations.push_back(record.num_iterations);
    result.residuals.push_back(record.final_residual_norm);
    result.total += static_cast<int>(record.num_iterations);
    result.all_converged = result.all_converged && record.converged();
  }
  return result;
}

class WarmStartGuessTest : public ::testing::TestWithParam<GuessType> {};

TEST_P(WarmStartGuessTest, FirstGuessGivesAConvergedSolve) {
  const auto system = warmstart::testing::MakeRandomSpdSystem({.size = 25, .seed = 1});
  testing::OwnedKsp ksp(MakeSolver(PETSC_COMM_WORLD, GetParam()));
  testing::DistributedSystem petsc_system(PETSC_COMM_WORLD, system.matrix, Vector::Ones(25));
  Mat a = petsc_system.a;
  Vec b = petsc_system.b, x = petsc_system.x;
  const auto record = testing::Solve(ksp, a, b, x);
  EXPECT_TRUE(record.converged()) << record.reason;
  EXPECT_LE(record.final_residual_norm, 1e-8 * record.rhs_norm * (1 + kResidualSlack));
}

TEST_P(WarmStartGuessTest, GuessFollowsSizeChanges) {
  KSPGuess guess = nullptr;
  testing::OwnedKsp ksp(MakeSolver(PETSC_COMM_WORLD, GetParam(), &guess));
  int previous_size = -1;
  for (int size : {40, 40, 40, 70, 70, 12}) {
    const auto system = warmstart::testing::MakeRandomSpdSystem({.size = size, .seed = 2u + size});
    if (previous_size != -1 && size != previous_size) KSPReset(ksp);  // PETSc's rule for new sizes
    previous_size = size;
    testing::DistributedSystem petsc_system(PETSC_COMM_WORLD, system.matrix, Vector::Ones(size));
    Mat a = petsc_system.a;
    Vec b = petsc_system.b, x = petsc_system.x;
    const auto record = testing::Solve(ksp, a, b, x);
    EXPECT_TRUE(record.converged()) << "size " << size << ": " << record.reason;
    EXPECT_LE(record.final_residual_norm, 1e-8 * record.rhs_norm * (1 + kResidualSlack));
  }
  GuessCounters counters;
  ASSERT_PETSC(GetGuessCounters(guess, &counters));
  EXPECT_EQ(counters.num_predictions, 6);
  EXPECT_EQ(counters.num_history_drops, 2);  // 40 -> 70 -> 12
  EXPECT_EQ(counters.num_ignored_observations, 0);
}

TEST_P(WarmStartGuessTest, NonFiniteObservationIsIgnored) {
  const auto system = warmstart::testing::MakeRandomSpdSystem({.size = 20, .seed = 3});
  KSPGuess guess = nullptr;
  testing::OwnedKsp ksp(MakeSolver(PETSC_COMM_WORLD, GetParam(), &guess));
  testing::DistributedSystem petsc_system(PETSC_COMM_WORLD, system.matrix, Vector::Ones(20));
  Mat a = petsc_system.a;
  Vec b = petsc_system.b, x = petsc_system.x;
  testing::Solve(ksp, a, b, x);
  Vector bad = Vector::Ones(20);
  bad[2] = std::numeric_limits<double>::quiet_NaN();
  Vec bad_solution = ToPetscVector(a, bad);
  ASSERT_PETSC(KSPGuessUpdate(guess, b, bad_solution));
  GuessCounters counters;
  ASSERT_PETSC(GetGuessCounters(guess, &counters));
  EXPECT_EQ(counters.num_ignored_observations, 1);
  const auto record = testing::Solve(ksp, a, b, x);
  EXPECT_TRUE(record.converged());
  ASSERT_PETSC(GetGuessCounters(guess, &counters));
  EXPECT_EQ(counters.num_rejected_guesses, 0);
  VecDestroy(&bad_solution);
}

TEST_P(WarmStartGuessTest, NeverMakesTheSolveFail) {
  // Solutions that jump (sign flips, scale changes of 1e3): history guesses are bad here, which
  // may cost iterations but never convergence.
  const auto system =
      warmstart::testing::MakeRandomSpdSystem({.size = 60, .scale_spread = 10, .seed = 4});
  testing::OwnedKsp ksp(MakeSolver(PETSC_COMM_WORLD, GetParam()));
  Mat a = ToPetscMatrix(PETSC_COMM_WORLD, system.matrix);
  for (int k = 0; k < 12; ++k) {
    const Vector rhs = Vector::LinSpaced(60, -1.0, 1.0) * ((k % 2 == 0) ? 1.0 : -1e3) +
                       Vector::Constant(60, k);
    Vec b = ToPetscVector(a, rhs), x = nullptr;
    VecDuplicate(b, &x);
    const auto record = testing::Solve(ksp, a, b, x);
    EXPECT_TRUE(record.converged()) << "system " << k << ": " << record.reason;
    EXPECT_LE(record.final_residual_norm, 1e-8 * record.rhs_norm * (1 + kResidualSlack))
        << "system " << k;
    VecDestroy(&x);
    VecDestroy(&b);
  }
  MatDestroy(&a);
}

TEST_P(WarmStartGuessTest, ZeroRhsGivesTheZeroSolutionWithoutARejection) {
  // After a history, b = 0: every guess must give x = 0 (scaled guesses scale to zero, Galerkin
  // guesses have zero coefficients), and none of that is a rejection.
  const auto system = warmstart::testing::MakeRandomSpdSystem({.size = 30, .seed = 11});
  KSPGuess guess = nullptr;
  testing::OwnedKsp ksp(MakeSolver(PETSC_COMM_WORLD, GetParam(), &guess));
  testing::DistributedSystem first(PETSC_COMM_WORLD, system.matrix, Vector::Ones(30));
  testing::Solve(ksp, first);
  testing::DistributedSystem zero(PETSC_COMM_WORLD, system.matrix, Vector::Zero(30));
  const auto record = testing::Solve(ksp, zero);
  EXPECT_TRUE(record.converged()) << record.reason;
  EXPECT_EQ(record.num_iterations, 0);
  EXPECT_EQ(testing::Gather(zero.x).norm(), 0.0);
  GuessCounters counters;
  ASSERT_PETSC(GetGuessCounters(guess, &counters));
  EXPECT_EQ(counters.num_rejected_guesses, 0);
}

TEST_P(WarmStartGuessTest, ResetGivesTheGuessOfAFreshInstance) {
  const auto system = warmstart::testing::MakeRandomSpdSystem({.size = 30, .seed = 5});
  KSPGuess used = nullptr, fresh = nullptr;
  testing::OwnedKsp ksp_used(MakeSolver(PETSC_COMM_WORLD, GetParam(), &used));
  testing::OwnedKsp ksp_fresh(MakeSolver(PETSC_COMM_WORLD, GetParam(), &fresh));
  Mat a = ToPetscMatrix(PETSC_COMM_WORLD, system.matrix);
  KSPSetOperators(ksp_used, a, a);
  KSPSetOperators(ksp_fresh, a, a);
  Vec b = ToPetscVector(a, Vector::LinSpaced(30, 0.0, 1.0));
  Vec x_used = nullptr, x_fresh = nullptr;
  VecDuplicate(b, &x_used);
  VecDuplicate(b, &x_fresh);
  ASSERT_PETSC(KSPGuessSetUp(used));
  ASSERT_PETSC(KSPGuessFormGuess(used, b, x_used));  // fixes the layout
  for (int k = 1; k <= 4; ++k) {
    Vec solution = ToPetscVector(a, Vector::Constant(30, k));
    ASSERT_PETSC(KSPGuessUpdate(used, b, solution));
    VecDestroy(&solution);
  }
  ASSERT_PETSC(ResetGuess(used));
  VecSet(x_used, 0.0);
  ASSERT_PETSC(KSPGuessSetUp(used));
  ASSERT_PETSC(KSPGuessSetUp(fresh));
  ASSERT_PETSC(KSPGuessFormGuess(used, b, x_used));
  ASSERT_PETSC(KSPGuessFormGuess(fresh, b, x_fresh));
  PetscBool equal = PETSC_FALSE;
  VecEqual(x_used, x_fresh, &equal);
  EXPECT_TRUE(equal);
  VecDestroy(&x_used);
  VecDestroy(&x_fresh);
  VecDestroy(&b);
  MatDestroy(&a);
}

TEST_P(WarmStartGuessTest, SameHistoryGivesIdenticalSolves) {
  testing::OwnedKsp first(MakeSolver(PETSC_COMM_WORLD, GetParam()));
  testing::OwnedKsp second(MakeSolver(PETSC_COMM_WORLD, GetParam()));
  const SequenceResult a = RunChainSequence(PETSC_COMM_WORLD, first, 6);
  const SequenceResult b = RunChainSequence(PETSC_COMM_WORLD, second, 6);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.residuals, b.residuals);  // bit for bit: the same operations in the same order
}

TEST_P(WarmStartGuessTest, SavesIterationsOnASlowlyVaryingSequence) {
  if (GetParam() == GuessType::kZero) GTEST_SKIP() << "the baseline itself";
  if (GetParam() == GuessType::kLearned) GTEST_SKIP() << "the test's Jacobi callback is no model";
  constexpr int kNumSystems = 40;
  testing::OwnedKsp zero(testing::MakeConjugateGradient(PETSC_COMM_WORLD));
  testing::OwnedKsp warm(MakeSolver(PETSC_COMM_WORLD, GetParam()));
  const SequenceResult cold = RunChainSequence(PETSC_COMM_WORLD, zero, kNumSystems);
  const SequenceResult warmed = RunChainSequence(PETSC_COMM_WORLD, warm, kNumSystems);
  EXPECT_TRUE(cold.all_converged && warmed.all_converged);
  RecordProperty("zero_iterations", cold.total);
  RecordProperty("warm_iterations", warmed.total);
  EXPECT_LE(warmed.total, (1.0 - kMinimumIterationSaving) * cold.total)
      << GuessTypeToString(GetParam()) << ": " << warmed.total << " vs zero " << cold.total;
}

TEST_P(WarmStartGuessTest, GarbageHistoryIsCaughtByTheSafeguard) {
  // A solution of 1e300 everywhere is finite, so it is kept; its energy overflows, so the
  // safeguard must replace the guess by zero (or, for Galerkin guesses, drop the direction).
  const auto system = warmstart::testing::MakeRandomSpdSystem({.size = 20, .seed = 6});
  KSPGuess guess = nullptr;
  testing::OwnedKsp ksp(MakeSolver(PETSC_COMM_WORLD, GetParam(), &guess));
  Mat a = ToPetscMatrix(PETSC_COMM_WORLD, system.matrix);
  KSPSetOperators(ksp, a, a);
  Vec b = ToPetscVector(a, Vector::Ones(20)), x = nullptr;
  VecDuplicate(b, &x);
  ASSERT_PETSC(KSPGuessSetUp(guess));
  ASSERT_PETSC(KSPGuessFormGuess(guess, b, x));
  Vec garbage = ToPetscVector(a, Vector::Constant(20, 1e300));
  ASSERT_PETSC(KSPGuessUpdate(guess, b, garbage));
  const auto record = testing::Solve(ksp, a, b, x);
  EXPECT_TRUE(record.converged()) << record.reason;
  EXPECT_LE(record.final_residual_norm, 1e-8 * record.rhs_norm * (1 + kResidualSlack));
  VecDestroy(&garbage);
  VecDestroy(&x);
  VecDestroy(&b);
  MatDestroy(&a);
}

TEST_P(WarmStartGuessTest, SameIterationCountsOnOneAndTwoRanks) {
  PetscMPIInt size = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  if (size == 1) GTEST_SKIP() << "needs mpiexec -n 2 (the ctest ...TwoRanks)";
  // Each rank solves the sequence alone (PETSC_COMM_SELF), then all ranks together. The
  // reductions sum in another order, and CG on these systems (condition numbers near 1e8)
  // amplifies that rounding: the final residuals differ by up to 0.3% between the two runs (both
  // below the tolerance), so only the counts and the tolerance are compared. The counts agree
  // exactly unless a residual ends within that rounding of the tolerance, which no solve of this
  // sequence does; a guess computed differently on one rank than in the serial run (a missing
  // reduction, a rank-dependent branch) changes them.
  testing::OwnedKsp serial(MakeSolver(PETSC_COMM_SELF, GetParam()));
  testing::OwnedKsp distributed(MakeSolver(PETSC_COMM_WORLD, GetParam()));
  const SequenceResult one = RunChainSequence(PETSC_COMM_SELF, serial, 12);
  const SequenceResult two = RunChainSequence(PETSC_COMM_WORLD, distributed, 12);
  EXPECT_TRUE(one.all_converged && two.all_converged);
  EXPECT_EQ(one.iterations, two.iterations);
}

INSTANTIATE_TEST_SUITE_P(AllTypes, WarmStartGuessTest,
                         ::testing::Values(GuessType::kZero, GuessType::kPrevious,
                                           GuessType::kExtrapolation, GuessType::kProjection,
                                           GuessType::kRecycled, GuessType::kLearned),
                         [](const auto& info) { return std::string(GuessTypeToString(info.param)); });

// Collects the message of the first error PETSc raises while it is pushed.
struct ErrorCapture {
  std::string message;
  static PetscErrorCode Handler(MPI_Comm, int, const char*, const char*, PetscErrorCode code,
                                PetscErrorType type, const char* message, void* context) {
    auto* self = static_cast<ErrorCapture*>(context);
    if (type == PETSC_ERROR_INITIAL && self->message.empty() && message != nullptr) {
      self->message = message;
    }
    return code;
  }
};

std::string SetFromOptionsError(const std::vector<std::pair<std::string, std::string>>& options) {
  for (const auto& [name, value] : options) PetscOptionsSetValue(nullptr, name.c_str(), value.c_str());
  testing::OwnedKsp ksp(testing::MakeConjugateGradient(PETSC_COMM_WORLD));
  KSPSetOptionsPrefix(ksp, "bad_");
  ErrorCapture capture;
  PetscPushErrorHandler(ErrorCapture::Handler, &capture);
  const PetscErrorCode code = KSPSetFromOptions(ksp);
  PetscPopErrorHandler();
  for (const auto& option : options) PetscOptionsClearValue(nullptr, option.first.c_str());
  return code == 0 ? "" : capture.message;
}

TEST(WarmStartGuessOptionsTest, UnknownTypeNamesTheOptionTheValueAndTheAllowedValues) {
  const std::string message = SetFromOptionsError(
      {{"-bad_ksp_guess_type", "warmstart"}, {"-bad_ksp_guess_warmstart_type", "fischer"}});
  EXPECT_EQ(message,
            "-bad_ksp_guess_warmstart_type: value \"fischer\" is not allowed (allowed: zero, "
            "previous, extrapolation, projection, recycled, learned)");
}

TEST(WarmStartGuessOptionsTest, HistorySizeOutOfRangeNamesTheRangeOfTheType) {
  const std::string message = SetFromOptionsError({{"-bad_ksp_guess_type", "warmstart"},
                                                   {"-bad_ksp_guess_warmstart_type", "extrapolation"},
                                                   {"-bad_ksp_guess_warmstart_history_size", "4"}});
  EXPECT_EQ(message,
            "-bad_ksp_guess_warmstart_history_size: value 4 is out of range ([2, 3] for "
            "extrapolation, an integer)");
}

TEST(WarmStartGuessOptionsTest, OptionsDatabaseSelectsTypeAndHistory) {
  PetscOptionsSetValue(nullptr, "-sel_ksp_guess_type", "warmstart");
  PetscOptionsSetValue(nullptr, "-sel_ksp_guess_warmstart_type", "projection");
  PetscOptionsSetValue(nullptr, "-sel_ksp_guess_warmstart_history_size", "6");
  PetscOptionsSetValue(nullptr, "-sel_ksp_guess_warmstart_energy_scaling", "false");
  testing::OwnedKsp ksp(testing::MakeConjugateGradient(PETSC_COMM_WORLD));
  KSPSetOptionsPrefix(ksp, "sel_");
  ASSERT_PETSC(KSPSetFromOptions(ksp));
  KSPGuess guess = nullptr;
  ASSERT_PETSC(KSPGetGuess(ksp, &guess));
  GuessOptions options;
  ASSERT_PETSC(GetGuessOptions(guess, &options));
  EXPECT_EQ(options.type, GuessType::kProjection);
  EXPECT_EQ(options.HistorySize(), 6);
  EXPECT_FALSE(options.energy_optimal_scaling);
  for (const char* name : {"-sel_ksp_guess_type", "-sel_ksp_guess_warmstart_type",
                           "-sel_ksp_guess_warmstart_history_size",
                           "-sel_ksp_guess_warmstart_energy_scaling"}) {
    PetscOptionsClearValue(nullptr, name);
  }
}

TEST(WarmStartGuessLearnedTest, CallbackReceivesTheRanksRows) {
  const auto system = warmstart::testing::MakeRandomSpdSystem({.size = 37, .seed = 7});
  const Vector rhs = Vector::LinSpaced(37, 1.0, 2.0);
  KSPGuess guess = nullptr;
  testing::OwnedKsp ksp(MakeSolver(PETSC_COMM_WORLD, GuessType::kLearned, &guess));
  testing::DistributedSystem petsc_system(PETSC_COMM_WORLD, system.matrix, rhs);
  Mat a = petsc_system.a;
  Vec b = petsc_system.b, x = petsc_system.x;
  PetscInt first = 0, end = 0;
  VecGetOwnershipRange(b, &first, &end);
  int calls = 0;
  SetLearnedGuessCallback(guess, [&](const LocalRows& rows, PetscScalar* out, std::string*) {
    ++calls;
    EXPECT_EQ(rows.first_row, first);
    EXPECT_EQ(rows.num_local_rows, end - first);
    EXPECT_EQ(rows.global_size, 37);
    for (PetscInt i = 0; i < rows.num_local_rows; ++i) {
      EXPECT_EQ(rows.rhs[i], rhs[first + i]);
      EXPECT_EQ(out[i], 0.0);  // zeroed on entry
    }
    return true;
  });
  const auto record = testing::Solve(ksp, a, b, x);
  EXPECT_TRUE(record.converged());
  EXPECT_EQ(calls, 1);
}

TEST(WarmStartGuessLearnedTest, ObserverReceivesTheRanksRowsOfEachSolution) {
  const auto system = warmstart::testing::MakeRandomSpdSystem({.size = 41, .seed = 11});
  const Vector rhs = Vector::LinSpaced(41, -1.0, 2.0);
  KSPGuess guess = nullptr;
  testing::OwnedKsp ksp(MakeSolver(PETSC_COMM_WORLD, GuessType::kLearned, &guess));
  testing::DistributedSystem petsc_system(PETSC_COMM_WORLD, system.matrix, rhs);
  Mat a = petsc_system.a;
  Vec b = petsc_system.b, x = petsc_system.x;
  PetscInt first = 0, end = 0;
  VecGetOwnershipRange(b, &first, &end);
  std::vector<std::vector<PetscScalar>> observed;
  SetLearnedObserveCallback(guess, [&](const LocalRows& rows, const PetscScalar* solution) {
    EXPECT_EQ(rows.first_row, first);
    EXPECT_EQ(rows.num_local_rows, end - first);
    EXPECT_EQ(rows.global_size, 41);
    EXPECT_EQ(rows.op, a);
    for (PetscInt i = 0; i < rows.num_local_rows; ++i) EXPECT_EQ(rows.rhs[i], rhs[first + i]);
    observed.emplace_back(solution, solution + rows.num_local_rows);
  });
  for (int solve = 0; solve < 2; ++solve) {
    const auto record = testing::Solve(ksp, a, b, x);
    EXPECT_TRUE(record.converged());
    ASSERT_EQ(observed.size(), static_cast<size_t>(solve + 1));
    const PetscScalar* values = nullptr;
    VecGetArrayRead(x, &values);
    for (PetscInt i = 0; i < end - first; ++i) EXPECT_EQ(observed.back()[i], values[i]);
    VecRestoreArrayRead(x, &values);
  }
  // A non-finite solution is not observed (as the other types ignore it).
  VecSet(x, NAN);
  ASSERT_PETSC(KSPGuessUpdate(guess, b, x));
  EXPECT_EQ(observed.size(), 2u);
}

TEST(GalerkinProjectionTest, ProjectionOntoSolutionsHoldingTheSolutionGivesIt) {
  // A^-1 b in the span gives A^-1 b (rounding of the A-orthonormalisation, 1e-10 relative on this
  // conditioning); no solution gives zero.
  const auto system = warmstart::testing::MakeRandomSpdSystem({.size = 30, .seed = 12});
  const Vector solution = Vector::LinSpaced(30, 1.0, 2.0);
  const Vector other = Vector::LinSpaced(30, -1.0, 0.5);
  Mat a = ToPetscMatrix(PETSC_COMM_WORLD, system.matrix);
  Vec b = ToPetscVector(a, system.matrix * solution);
  Vec u = ToPetscVector(a, 2.0 * solution + other), v = ToPetscVector(a, other);
  Vec guess = nullptr;
  VecDuplicate(b, &guess);
  int basis_size = -1;
  ASSERT_PETSC(ProjectOntoSolutions(a, b, {}, guess, &basis_size));
  EXPECT_EQ(basis_size, 0);
  EXPECT_EQ(testing::Gather(guess).norm(), 0.0);
  ASSERT_PETSC(ProjectOntoSolutions(a, b, {u, v}, guess, &basis_size));
  EXPECT_EQ(basis_size, 2);
  EXPECT_LE((testing::Gather(guess) - solution).norm(), 1e-10 * solution.norm());
  for (Vec* w : {&guess, &u, &v, &b}) VecDestroy(w);
  MatDestroy(&a);
}

TEST(WarmStartGuessLearnedTest, ExactGuessTakesZeroIterations) {
  const auto system = warmstart::testing::MakeRandomSpdSystem({.size = 40, .seed = 8});
  const Vector solution = Vector::LinSpaced(40, -1.0, 3.0);
  const Vector rhs = system.matrix * solution;
  KSPGuess guess = nullptr;
  testing::OwnedKsp ksp(MakeSolver(PETSC_COMM_WORLD, GuessType::kLearned, &guess));
  SetLearnedGuessCallback(guess, [&](const LocalRows& rows, PetscScalar* out, std::string*) {
    for (PetscInt i = 0; i < rows.num_local_rows; ++i) out[i] = solution[rows.first_row + i];
    return true;
  });
  testing::DistributedSystem petsc_system(PETSC_COMM_WORLD, system.matrix, rhs);
  Mat a = petsc_system.a;
  Vec b = petsc_system.b, x = petsc_system.x;
  const auto record = testing::Solve(ksp, a, b, x);
  EXPECT_TRUE(record.converged());
  EXPECT_EQ(record.num_iterations, 0);
}

TEST(WarmStartGuessLearnedTest, ScaledGuessIsNeverWorseThanZeroInTheEnergyNorm) {
  // A poor guess (the solution's negative plus noise): after the energy-optimal scaling its
  // A-norm error is at most that of zero, ||x*||_A; the margin is rounding (1e-12 relative).
  const auto system = warmstart::testing::MakeRandomSpdSystem({.size = 50, .seed = 9});
  const Vector solution = Vector::LinSpaced(50, 1.0, 2.0);
  const Vector rhs = system.matrix * solution;
  const Vector poor = -3.0 * solution + Vector::LinSpaced(50, -5.0, 5.0);
  KSPGuess guess = nullptr;
  testing::OwnedKsp ksp(MakeSolver(PETSC_COMM_WORLD, GuessType::kLearned, &guess));
  SetLearnedGuessCallback(guess, [&](const LocalRows& rows, PetscScalar* out, std::string*) {
    for (PetscInt i = 0; i < rows.num_local_rows; ++i) out[i] = poor[rows.first_row + i];
    return true;
  });
  Mat a = ToPetscMatrix(PETSC_COMM_WORLD, system.matrix);
  KSPSetOperators(ksp, a, a);
  Vec b = ToPetscVector(a, rhs), x = nullptr;
  VecDuplicate(b, &x);
  VecSet(x, 0.0);
  ASSERT_PETSC(KSPGuessSetUp(guess));
  ASSERT_PETSC(KSPGuessFormGuess(guess, b, x));
  const Vector x0 = testing::Gather(x);
  const Vector error = x0 - solution;
  EXPECT_LE(error.dot(system.matrix * error),
            solution.dot(system.matrix * solution) * (1 + 1e-12));
  GuessCounters counters;
  ASSERT_PETSC(GetGuessCounters(guess, &counters));
  EXPECT_EQ(counters.num_scaled_guesses, 1);
  EXPECT_LT(counters.last_scale, 0.0);  // the poor guess points the wrong way
  VecDestroy(&x);
  VecDestroy(&b);
  MatDestroy(&a);
}

TEST(WarmStartGuessLearnedTest, FailureOnOneRankGivesZeroOnAll) {
  const auto system = warmstart::testing::MakeRandomSpdSystem({.size = 30, .seed = 10});
  KSPGuess guess = nullptr;
  testing::OwnedKsp ksp(MakeSolver(PETSC_COMM_WORLD, GuessType::kLearned, &guess));
  PetscMPIInt rank = 0, size = 1;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  SetLearnedGuessCallback(guess, [&](const LocalRows& rows, PetscScalar* out, std::string* error) {
    for (PetscInt i = 0; i < rows.num_local_rows; ++i) out[i] = 1.0;
    if (rank == size - 1) {
      *error = "no model for these rows";
      return false;
    }
    return true;
  });
  testing::DistributedSystem petsc_system(PETSC_COMM_WORLD, system.matrix, Vector::Ones(30));
  Mat a = petsc_system.a;
  Vec b = petsc_system.b, x = petsc_system.x;
  const auto record = testing::Solve(ksp, a, b, x);
  EXPECT_TRUE(record.converged());
  GuessCounters counters;
  ASSERT_PETSC(GetGuessCounters(guess, &counters));
  EXPECT_EQ(counters.num_rejected_guesses, 1);
  EXPECT_EQ(counters.last_error, rank == size - 1 ? "no model for these rows"
                                                  : "the learned guess failed on another rank");
}

}  // namespace
}  // namespace warmstart::petsc
