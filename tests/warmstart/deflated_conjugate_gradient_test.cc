// Deflated CG with a recycled space: savings on slowly varying sequences, the Galerkin start, the
// safeguard against stale and garbage spaces, the refresh rule, and option validation.
#include "warmstart/deflated_conjugate_gradient.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <limits>

#include "warmstart/classical_warm_starts.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/solve_with_warm_start.h"
#include "warmstart/test_problems.h"

namespace warmstart {
namespace {

// Measured on the sequences below (docs/warmstart.md, recycled_bench): recycled(8) needs 0.43x
// (chain) and 0.54x (diffusion) of plain CG's iterations over 40 systems; 0.75 still fails a space
// that saves only what a stale or badly harvested one does (0.8-0.95x measured while developing).
constexpr double kMaximumIterationRatio = 0.75;
// Residuals are compared with the threshold they were tested against, after one more
// recomputation: a few ulps relative.
constexpr double kThresholdSlack = 1e-6;

StoppingCriteria Criteria(double relative_tolerance = 1e-8) {
  return {20000, relative_tolerance, 0.0};
}

double TrueResidual(const SparseMatrix& matrix, const Vector& rhs, const Vector& x) {
  return (rhs - matrix * x).norm();
}

// Total iterations of `solver` over the first `num_systems` systems of `sequence`.
template <typename Sequence>
long TotalIterations(const Sequence& sequence, int num_systems, LinearSolver& solver) {
  long total = 0;
  SparseMatrix matrix;
  Vector rhs, x;
  for (int k = 0; k < num_systems; ++k) {
    sequence.System(k, &matrix, &rhs);
    SparseMatrixOperator op(matrix);
    x.resize(0);
    const SolveSummary summary = solver.Solve(op, rhs, Criteria(1e-6), &x);
    EXPECT_TRUE(summary.IsConverged()) << "system " << k << ": " << summary.BriefReport();
    EXPECT_LE(TrueResidual(matrix, rhs, x), summary.tolerance * (1 + kThresholdSlack));
    total += summary.num_iterations;
  }
  return total;
}

TEST(DeflatedConjugateGradientTest, NeedsFewerIterationsThanConjugateGradientOnADiffusionSequence) {
  const testing::DiffusionSystemSequence sequence({.grid = 30});
  ConjugateGradientSolver plain;
  DeflatedConjugateGradientSolver deflated;
  const long plain_iterations = TotalIterations(sequence, 40, plain);
  const long deflated_iterations = TotalIterations(sequence, 40, deflated);
  RecordProperty("plain_iterations", static_cast<int>(plain_iterations));
  RecordProperty("deflated_iterations", static_cast<int>(deflated_iterations));
  EXPECT_LE(deflated_iterations, kMaximumIterationRatio * plain_iterations)
      << deflated_iterations << " vs " << plain_iterations;
  EXPECT_EQ(deflated.recycled_dimension(), 8);
}

TEST(DeflatedConjugateGradientTest, NeedsFewerIterationsThanConjugateGradientOnAChainSequence) {
  const testing::ChainSystemSequence sequence({.num_joints = 60, .seed = 3}, 0.02);
  ConjugateGradientSolver plain;
  DeflatedConjugateGradientSolver deflated;
  const long plain_iterations = TotalIterations(sequence, 40, plain);
  const long deflated_iterations = TotalIterations(sequence, 40, deflated);
  EXPECT_LE(deflated_iterations, kMaximumIterationRatio * plain_iterations)
      << deflated_iterations << " vs " << plain_iterations;
}

TEST(DeflatedConjugateGradientTest, EveryPreconditionerConvergesAndSaves) {
  const testing::DiffusionSystemSequence sequence({.grid = 20});
  for (PreconditionerType type : AllPreconditionerTypes()) {
    SCOPED_TRACE(PreconditionerTypeToString(type));
    ConjugateGradientOptions plain_options;
    plain_options.preconditioner = type;
    plain_options.block_size = 4;
    DeflatedConjugateGradientOptions options;
    options.preconditioner = type;
    options.block_size = 4;
    ConjugateGradientSolver plain(plain_options);
    DeflatedConjugateGradientSolver deflated(options);
    const long plain_iterations = TotalIterations(sequence, 20, plain);
    const long deflated_iterations = TotalIterations(sequence, 20, deflated);
    EXPECT_LT(deflated_iterations, plain_iterations);
  }
}

TEST(DeflatedConjugateGradientTest, GalerkinStartNeverIncreasesTheEnergyErrorOfTheGuess) {
  // x0 = x_-1 + W (W'AW)^-1 W' r_-1 minimises the A-norm error over x_-1 + span W, so it is never
  // worse than x_-1 in that norm, whatever x_-1 is.
  const testing::DiffusionSystemSequence sequence({.grid = 20});
  SparseMatrix matrix;
  Vector rhs;
  DeflatedConjugateGradientSolver solver;
  for (int k = 0; k < 3; ++k) {  // harvest a space
    sequence.System(k, &matrix, &rhs);
    SparseMatrixOperator op(matrix);
    Vector x;
    ASSERT_TRUE(solver.Solve(op, rhs, Criteria(), &x).IsConverged());
  }
  sequence.System(3, &matrix, &rhs);
  SparseMatrixOperator op(matrix);
  const Vector exact = Matrix(matrix).llt().solve(rhs);
  auto energy_error = [&](const Vector& x) {
    const Vector e = x - exact;
    return std::sqrt(e.dot(matrix * e));
  };
  std::srand(5);
  for (const Vector& guess : {Vector(Vector::Zero(rhs.size())), Vector(exact * 0.9),
                              Vector(Vector::Random(rhs.size()))}) {
    Vector x = guess;
    // One iteration: the iterate is the Galerkin start plus one deflated step, which also
    // decreases the energy error; the start itself is checked through the summary.
    const SolveSummary summary = solver.Solve(op, rhs, {1, 1e-12, 0.0}, &x);
    EXPECT_EQ(summary.recycled_dimension, 8) << summary.BriefReport();
    EXPECT_LE(energy_error(x), energy_error(guess)) << summary.BriefReport();
    EXPECT_LE(summary.deflated_initial_residual_norm, 1.0001 * summary.initial_residual_norm)
        << summary.BriefReport();
  }
}

// A solver that has harvested a space from `num_systems` systems of the diffusion sequence.
void Harvest(DeflatedConjugateGradientSolver* solver, int num_systems) {
  const testing::DiffusionSystemSequence sequence({.grid = 20});
  SparseMatrix matrix;
  Vector rhs;
  for (int k = 0; k < num_systems; ++k) {
    sequence.System(k, &matrix, &rhs);
    SparseMatrixOperator op(matrix);
    Vector x;
    solver->Solve(op, rhs, Criteria(), &x);
  }
}

struct GarbageCase {
  const char* name;
  Matrix space;
  const char* note;  // expected in recycled_space_note; nullptr: the space may be kept
};

TEST(DeflatedConjugateGradientTest, GarbageSpacesNeverMakeASolveFailOrGiveAWrongAnswer) {
  const SparseMatrix matrix = testing::MakeRandomSpdSystem({.size = 200, .scale_spread = 10,
                                                            .seed = 7}).matrix;
  const int n = static_cast<int>(matrix.rows());
  std::srand(11);
  Matrix with_nan = Matrix::Random(n, 8);
  with_nan(3, 2) = std::numeric_limits<double>::quiet_NaN();
  Matrix with_inf = Matrix::Random(n, 8);
  with_inf(7, 0) = std::numeric_limits<double>::infinity();
  Matrix dependent = Matrix::Random(n, 8);
  dependent.col(5) = dependent.col(1);
  dependent.col(6) = 1e-3 * dependent.col(2);
  Matrix huge = Matrix::Random(n, 4);
  huge.col(0) *= 1e200;
  const std::vector<GarbageCase> cases = {
      {"NaN", with_nan, "not finite"},
      {"inf", with_inf, "not finite"},
      {"wrong size", Matrix::Random(n + 5, 8), "rows"},
      {"zero", Matrix::Zero(n, 8), "not positive definite"},
      {"dependent", dependent, "dependent"},
      {"overflowing", huge, "dropped"},
      {"random", Matrix::Random(n, 8), nullptr},
      {"one column of ones", Matrix::Ones(n, 1), nullptr},
  };
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::LinSpaced(n, -1.0, 2.0);
  for (const GarbageCase& garbage : cases) {
    SCOPED_TRACE(garbage.name);
    DeflatedConjugateGradientSolver solver;
    solver.SetRecycledSpace(garbage.space);
    Vector x;
    const SolveSummary summary = solver.Solve(op, rhs, Criteria(), &x);
    ASSERT_TRUE(summary.IsConverged()) << summary.BriefReport();
    EXPECT_LE(TrueResidual(matrix, rhs, x), summary.tolerance * (1 + kThresholdSlack));
    if (garbage.note != nullptr) {
      EXPECT_NE(summary.recycled_space_note.find(garbage.note), std::string::npos)
          << summary.recycled_space_note;
    }
    // The solve harvested a fresh, finite space of this system's size.
    EXPECT_EQ(solver.recycled_space().rows(), n);
    EXPECT_TRUE(solver.recycled_space().allFinite());
  }
}

TEST(DeflatedConjugateGradientTest, StaleSpaceOfAnotherProblemIsDroppedOrHarmless) {
  DeflatedConjugateGradientSolver solver;
  Harvest(&solver, 4);  // 400 unknowns
  ASSERT_EQ(solver.recycled_dimension(), 8);
  // Another problem of the same size (a permuted, rescaled chain would do; a random SPD system
  // has other eigenvectors altogether) and one of another size.
  const SparseMatrix same_size = testing::MakeRandomSpdSystem({.size = 400, .seed = 3}).matrix;
  const SparseMatrix other_size = testing::MakeRigidBodyChainSystem({.num_joints = 12});
  for (const SparseMatrix* matrix : {&same_size, &other_size}) {
    SparseMatrixOperator op(*matrix);
    const Vector rhs = Vector::Ones(matrix->rows());
    Vector x;
    const SolveSummary summary = solver.Solve(op, rhs, Criteria(), &x);
    ASSERT_TRUE(summary.IsConverged()) << summary.BriefReport();
    EXPECT_LE(TrueResidual(*matrix, rhs, x), summary.tolerance * (1 + kThresholdSlack));
  }
  // The size change was reported.
  SparseMatrixOperator op(same_size);
  Vector x;
  const SolveSummary summary = solver.Solve(op, Vector::Ones(400), Criteria(), &x);
  EXPECT_NE(summary.recycled_space_note.find("rows, the system 400"), std::string::npos)
      << summary.recycled_space_note;
  EXPECT_EQ(summary.recycled_dimension, 0);
}

TEST(DeflatedConjugateGradientTest, SpaceOnWhichTheOperatorIsIndefiniteIsDroppedNotHidden) {
  SparseMatrix matrix = testing::MakeRandomSpdSystem({.size = 30, .seed = 9}).matrix;
  matrix.coeffRef(7, 7) = -matrix.coeff(7, 7);
  SparseMatrixOperator op(matrix);
  // No preconditioner: Jacobi would reject the negative diagonal entry before the space is seen.
  DeflatedConjugateGradientOptions options;
  options.preconditioner = PreconditionerType::kNone;
  DeflatedConjugateGradientSolver solver(options);
  Matrix space = Matrix::Zero(30, 2);
  space(7, 0) = 1.0;  // the direction of negative curvature
  space(3, 1) = 1.0;
  solver.SetRecycledSpace(space);
  Vector x;
  const SolveSummary summary = solver.Solve(op, Vector::Ones(30), Criteria(), &x);
  EXPECT_NE(summary.recycled_space_note.find("indefinite"), std::string::npos)
      << summary.recycled_space_note;
  EXPECT_TRUE(x.allFinite());
  if (summary.IsConverged()) {
    EXPECT_LE(TrueResidual(matrix, Vector::Ones(30), x), summary.tolerance * (1 + kThresholdSlack));
  } else {
    EXPECT_EQ(summary.termination_type, TerminationType::kNumericalFailure) << summary.BriefReport();
  }
}

TEST(DeflatedConjugateGradientTest, ExactLowModesDeflatedSaveIterationsFromTheFirstSolve) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 40, .seed = 5});
  const Vector scale = Vector(matrix.diagonal()).cwiseSqrt().cwiseInverse();
  const Eigen::SelfAdjointEigenSolver<Matrix> eigen(scale.asDiagonal() * Matrix(matrix) *
                                                    scale.asDiagonal());
  const Matrix modes = scale.asDiagonal() * eigen.eigenvectors().leftCols(8);
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::LinSpaced(matrix.rows(), 1.0, 2.0);
  ConjugateGradientSolver plain;
  DeflatedConjugateGradientSolver deflated;
  deflated.SetRecycledSpace(modes);
  Vector x_plain, x_deflated;
  const SolveSummary plain_summary = plain.Solve(op, rhs, Criteria(), &x_plain);
  const SolveSummary deflated_summary = deflated.Solve(op, rhs, Criteria(), &x_deflated);
  ASSERT_TRUE(plain_summary.IsConverged() && deflated_summary.IsConverged());
  EXPECT_EQ(deflated_summary.recycled_dimension, 8);
  EXPECT_TRUE(deflated_summary.recycled_space_note.empty()) << deflated_summary.recycled_space_note;
  EXPECT_LT(deflated_summary.num_iterations, kMaximumIterationRatio * plain_summary.num_iterations)
      << deflated_summary.BriefReport() << " vs " << plain_summary.BriefReport();
}

TEST(DeflatedConjugateGradientTest, HarvestedSpaceApproximatesTheLowestModes) {
  // Repeated solves of one system with different right-hand sides: the harvested Ritz values
  // approach the lowest eigenvalues of the Jacobi-scaled matrix (from above, as Ritz values do).
  const testing::DiffusionSystemSequence sequence({.grid = 16});
  SparseMatrix matrix;
  Vector rhs;
  sequence.System(0, &matrix, &rhs);
  SparseMatrixOperator op(matrix);
  DeflatedConjugateGradientSolver solver;
  std::srand(3);
  for (int k = 0; k < 6; ++k) {
    Vector x;
    ASSERT_TRUE(solver.Solve(op, Vector::Random(rhs.size()), Criteria(), &x).IsConverged());
  }
  const Vector scale = Vector(matrix.diagonal()).cwiseSqrt().cwiseInverse();
  const Vector exact = Eigen::SelfAdjointEigenSolver<Matrix>(
                           scale.asDiagonal() * Matrix(matrix) * scale.asDiagonal())
                           .eigenvalues()
                           .head(8);
  const Matrix w = scale.cwiseInverse().asDiagonal() * solver.recycled_space();
  const Matrix gram = w.transpose() * w;
  const Matrix energy = w.transpose() * scale.asDiagonal() * Matrix(matrix) * scale.asDiagonal() * w;
  const Vector ritz =
      Eigen::GeneralizedSelfAdjointEigenSolver<Matrix>(energy, gram).eigenvalues();
  // 1% of the eigenvalue: what six solves of a 256-unknown system give (measured below 0.1% for
  // the lowest four); an unharvested or wrong space is off by factors.
  constexpr double kRitzAccuracy = 0.01;
  for (int i = 0; i < 8; ++i) {
    EXPECT_GE(ritz[i], exact[i] * (1 - 1e-8)) << i;
    EXPECT_LE(ritz[i], exact[i] * (1 + kRitzAccuracy)) << i << ": " << ritz[i] << " vs " << exact[i];
  }
}

TEST(DeflatedConjugateGradientTest, SpaceThatDoesNotHelpIsDroppedByTheRefreshRule) {
  // A demanding ratio: a random space cannot make the iteration twice as fast per decade as the
  // plain one, so the rule drops it after the solve and the next solve is plain again.
  const testing::DiffusionSystemSequence sequence({.grid = 20});
  SparseMatrix matrix;
  Vector rhs;
  sequence.System(0, &matrix, &rhs);
  SparseMatrixOperator op(matrix);
  DeflatedConjugateGradientOptions options;
  options.max_rate_ratio = 0.5;
  DeflatedConjugateGradientSolver solver(options);
  Vector x;
  ASSERT_TRUE(solver.Solve(op, rhs, Criteria(), &x).IsConverged());  // plain: the reference
  std::srand(2);
  solver.SetRecycledSpace(Matrix::Random(rhs.size(), 8));
  x.resize(0);
  const SolveSummary summary = solver.Solve(op, rhs, Criteria(), &x);
  ASSERT_TRUE(summary.IsConverged()) << summary.BriefReport();
  EXPECT_EQ(summary.recycled_dimension, 8);
  EXPECT_NE(summary.recycled_space_note.find("dropped after this solve"), std::string::npos)
      << summary.BriefReport();
  EXPECT_EQ(solver.recycled_dimension(), 0);
}

TEST(DeflatedConjugateGradientTest, CombinesWithAnyWarmStartThroughSolveWithWarmStart) {
  const testing::DiffusionSystemSequence sequence({.grid = 30});
  ConjugateGradientSolver plain;
  DeflatedConjugateGradientSolver deflated;
  ProjectionWarmStart projection_plain(4), projection_deflated(4);
  long plain_iterations = 0, combined_iterations = 0;
  SparseMatrix matrix;
  Vector rhs, x_plain, x_combined;
  for (int k = 0; k < 30; ++k) {
    sequence.System(k, &matrix, &rhs);
    SparseMatrixOperator op(matrix);
    const SolveSummary a =
        SolveWithWarmStart(plain, projection_plain, op, rhs, Criteria(1e-6), &x_plain);
    const SolveSummary b =
        SolveWithWarmStart(deflated, projection_deflated, op, rhs, Criteria(1e-6), &x_combined);
    ASSERT_TRUE(a.IsConverged() && b.IsConverged()) << b.BriefReport();
    EXPECT_LE(TrueResidual(matrix, rhs, x_combined), b.tolerance * (1 + kThresholdSlack));
    plain_iterations += a.num_iterations;
    combined_iterations += b.num_iterations;
  }
  EXPECT_LE(combined_iterations, kMaximumIterationRatio * plain_iterations)
      << combined_iterations << " vs projection(4) alone " << plain_iterations;
}

TEST(DeflatedConjugateGradientTest, OptionsAreValidatedWithKeyValueAndRange) {
  struct Case {
    void (*change)(DeflatedConjugateGradientOptions*);
    const char* message;
  };
  const std::vector<Case> cases = {
      {[](DeflatedConjugateGradientOptions* o) { o->recycled_dimension = 0; },
       "recycled_dimension: value 0 is out of range ([1, 256], an integer)"},
      {[](DeflatedConjugateGradientOptions* o) { o->recycled_dimension = 300; },
       "recycled_dimension: value 300 is out of range ([1, 256], an integer)"},
      {[](DeflatedConjugateGradientOptions* o) { o->harvest_num_directions = 0; },
       "harvest_num_directions: value 0 is out of range ([1, 512], an integer)"},
      {[](DeflatedConjugateGradientOptions* o) { o->max_condition_number = 1.0; },
       "max_condition_number: value 1 is out of range (> 1)"},
      {[](DeflatedConjugateGradientOptions* o) { o->max_rate_ratio = 0.0; },
       "max_rate_ratio: value 0 is out of range (> 0)"},
      {[](DeflatedConjugateGradientOptions* o) {
         o->preconditioner = PreconditionerType::kBlockJacobi;
         o->block_size = 0;
       },
       "block_size: value 0 is out of range ([1, 1000], an integer)"},
  };
  for (const Case& c : cases) {
    DeflatedConjugateGradientOptions options;
    c.change(&options);
    std::string error;
    EXPECT_EQ(CreateDeflatedConjugateGradientSolver(options, &error), nullptr) << c.message;
    EXPECT_EQ(error, c.message);
    // A solver built anyway reports the same message as invalid input, x untouched.
    DeflatedConjugateGradientSolver solver(options);
    const SparseMatrix matrix = testing::MakeRandomSpdSystem({.size = 10}).matrix;
    SparseMatrixOperator op(matrix);
    Vector x = Vector::Constant(10, 0.25);
    const SolveSummary summary = solver.Solve(op, Vector::Ones(10), Criteria(), &x);
    EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
    EXPECT_NE(summary.message.find(c.message), std::string::npos) << summary.message;
    EXPECT_EQ(x, Vector::Constant(10, 0.25));
  }
  // block_size is checked only for block_jacobi.
  DeflatedConjugateGradientOptions options;
  options.block_size = 0;
  std::string error;
  EXPECT_NE(CreateDeflatedConjugateGradientSolver(options, &error), nullptr) << error;
  std::string text_error;
  EXPECT_FALSE(DeflatedConjugateGradientSchema().SetFromText(
      "recycled_dimension", "eight", "--recycled_dimension", &options, &text_error));
  EXPECT_EQ(text_error,
            "--recycled_dimension: value 'eight' is out of range ([1, 256], an integer)");
}

TEST(DeflatedConjugateGradientTest, NameAndSummarySayWhatWasDeflated) {
  DeflatedConjugateGradientSolver solver;
  EXPECT_EQ(solver.Name(), "deflated_conjugate_gradient(jacobi,8)");
  DeflatedConjugateGradientOptions options;
  options.preconditioner = PreconditionerType::kBlockJacobi;
  options.recycled_dimension = 32;
  EXPECT_EQ(DeflatedConjugateGradientSolver(options).Name(),
            "deflated_conjugate_gradient(block_jacobi,6,32)");
  Harvest(&solver, 2);
  const testing::DiffusionSystemSequence sequence({.grid = 20});
  SparseMatrix matrix;
  Vector rhs, x;
  sequence.System(2, &matrix, &rhs);
  SparseMatrixOperator op(matrix);
  const SolveSummary summary = solver.Solve(op, rhs, Criteria(), &x);
  EXPECT_EQ(summary.recycled_dimension, 8);
  EXPECT_GT(summary.recycled_space_seconds, 0.0);
  EXPECT_LE(summary.recycled_space_seconds, summary.time_in_seconds);
  EXPECT_NE(summary.BriefReport().find("recycled 8 directions"), std::string::npos)
      << summary.BriefReport();
  // A plain CG summary leaves the fields at -1.
  ConjugateGradientSolver plain;
  x.resize(0);
  EXPECT_EQ(plain.Solve(op, rhs, Criteria(), &x).recycled_dimension, -1);
}

}  // namespace
}  // namespace warmstart
