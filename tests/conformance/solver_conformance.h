// The solver conformance suite: properties every LinearSolver of the project must have. Instantiate
// it with a traits type providing:
//   static std::unique_ptr<warmstart::LinearSolver> Make();
//   static constexpr int kMaxIterations;     // budget that suffices for the systems below
// What a solver needs (entries, SPD, a block-tridiagonal or loop-free block pattern) and whether
// it starts from the guess is read from its requirements(), which the suite checks against its
// behaviour: a solver that solves only some patterns must reject the others as invalid input,
// naming the pattern, and must solve the patterns it claims (chains, trees of rigid bodies).
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <algorithm>
#include <iterator>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "warmstart/cholmod_solver.h"
#include "warmstart/linear_solver.h"
#include "warmstart/test_problems.h"

namespace warmstart::conformance {

// The residual a solver reports is recomputed from x in every solver; a fresh recomputation may
// differ only by rounding in the matrix-vector product: about n * eps * ||A|| ||x||, far below this
// fraction of ||b|| for the systems here.
constexpr double kResidualRecomputationTolerance = 1e-9;
constexpr double kRelativeTolerance = 1e-8;
// Comparisons of a residual with the threshold it was tested against allow for the rounding of
// recomputing it once more (a few ulps relative).
constexpr double kThresholdSlack = 1e-6;
// An exact guess (dense LLT, backward stable) differs from the returned x only by what the solver
// did with a residual already below tolerance: nothing for iterative solvers, a fresh solve for
// direct ones; 1e-10 relative covers the condition number (< 1e4 for that system) times eps.
constexpr double kExactGuessAgreement = 1e-10;

inline Vector DenseReference(const SparseMatrix& matrix, const Vector& rhs) {
  const Matrix dense = Matrix(matrix);
  return dense.llt().solve(rhs);
}

inline double TrueResidual(const SparseMatrix& matrix, const Vector& rhs, const Vector& x) {
  return (rhs - matrix * x).norm();
}

// True if `matrix` is block tridiagonal with 6x6 blocks (a chain's pattern).
inline bool IsBlockTridiagonal6(const SparseMatrix& matrix) {
  if (matrix.rows() % 6 != 0) return false;
  for (Eigen::Index row = 0; row < matrix.outerSize(); ++row) {
    for (SparseMatrix::InnerIterator it(matrix, row); it; ++it) {
      if (std::abs(row / 6 - it.col() / 6) > 1) return false;
    }
  }
  return true;
}

// The graph of 6x6 blocks (block i adjacent to k != i if any entry of block (i, k) is stored).
inline std::vector<std::set<int>> BlockGraph6(const SparseMatrix& matrix) {
  std::vector<std::set<int>> adjacent(matrix.rows() / 6);
  for (Eigen::Index row = 0; row < matrix.outerSize(); ++row) {
    for (SparseMatrix::InnerIterator it(matrix, row); it; ++it) {
      const int i = static_cast<int>(row / 6), k = static_cast<int>(it.col() / 6);
      if (i == k) continue;
      adjacent[i].insert(k);
      adjacent[k].insert(i);
    }
  }
  return adjacent;
}

// True if `matrix` has 6x6 blocks and its block graph is a tree of cliques (a "block graph":
// every biconnected component is complete), what a loop-free rod structure gives. Checked here
// independently of any solver through the characterisation chordal and diamond-free: every
// edge's common neighbours are pairwise adjacent, and repeatedly removing a vertex whose
// neighbours are pairwise adjacent removes every vertex. Quadratic or worse; for test sizes.
inline bool IsLoopFreeBlocks6(const SparseMatrix& matrix) {
  if (matrix.rows() % 6 != 0) return false;
  std::vector<std::set<int>> adjacent = BlockGraph6(matrix);
  auto pairwise_adjacent = [&](const std::vector<int>& vertices) {
    for (size_t m = 0; m < vertices.size(); ++m) {
      for (size_t n = m + 1; n < vertices.size(); ++n) {
        if (!adjacent[vertices[m]].count(vertices[n])) return false;
      }
    }
    return true;
  };
  const int num_blocks = static_cast<int>(adjacent.size());
  for (int u = 0; u < num_blocks; ++u) {
    for (int v : adjacent[u]) {
      if (v < u) continue;
      std::vector<int> common;
      std::set_intersection(adjacent[u].begin(), adjacent[u].end(), adjacent[v].begin(),
                            adjacent[v].end(), std::back_inserter(common));
      if (!pairwise_adjacent(common)) return false;  // a diamond
    }
  }
  std::vector<char> removed(num_blocks, 0);
  for (int num_removed = 0; num_removed < num_blocks; ++num_removed) {
    int simplicial = -1;
    for (int u = 0; u < num_blocks && simplicial < 0; ++u) {
      if (removed[u]) continue;
      const std::vector<int> neighbours(adjacent[u].begin(), adjacent[u].end());
      if (pairwise_adjacent(neighbours)) simplicial = u;
    }
    if (simplicial < 0) return false;  // a chordless cycle
    removed[simplicial] = 1;
    for (int v : adjacent[simplicial]) adjacent[v].erase(simplicial);
    adjacent[simplicial].clear();
  }
  return true;
}

template <typename Traits>
class SolverConformanceTest : public ::testing::Test {
 protected:
  std::unique_ptr<LinearSolver> MakeSolver() { return Traits::Make(); }
  static StoppingCriteria Criteria(int max_num_iterations = Traits::kMaxIterations,
                                   double relative_tolerance = kRelativeTolerance,
                                   double absolute_tolerance = 0.0) {
    return {max_num_iterations, relative_tolerance, absolute_tolerance};
  }
  bool Iterative() { return MakeSolver()->requirements().uses_initial_guess; }

  // True if the solver takes this pattern (it claims every pattern, or it claims this one).
  bool SupportsPattern(const SparseMatrix& matrix) {
    const SolverRequirements requirements = MakeSolver()->requirements();
    if (requirements.needs_block_tridiagonal && !IsBlockTridiagonal6(matrix)) return false;
    if (requirements.needs_loop_free_blocks && !IsLoopFreeBlocks6(matrix)) return false;
    return true;
  }
  bool PatternRestricted() {
    const SolverRequirements requirements = MakeSolver()->requirements();
    return requirements.needs_block_tridiagonal || requirements.needs_loop_free_blocks;
  }

  // A solver restricted to some patterns (block tridiagonal, loop-free blocks) must reject any
  // other pattern as invalid input, with a message naming the pattern and x untouched. Returns
  // true (the caller returns) when the matrix is such a pattern.
  bool RejectsUnsupportedPattern(const SparseMatrix& matrix) {
    if (SupportsPattern(matrix)) return false;
    const SolverRequirements requirements = MakeSolver()->requirements();
    SparseMatrixOperator op(matrix);
    const Vector rhs = Vector::LinSpaced(matrix.rows(), 1.0, 2.0);
    Vector x = Vector::Constant(matrix.rows(), 0.5);
    const Vector before = x;
    const SolveSummary summary = MakeSolver()->Solve(op, rhs, Criteria(), &x);
    EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput) << summary.BriefReport();
    const std::string pattern =
        requirements.needs_block_tridiagonal ? "block tridiagonal" : "loop-free";
    EXPECT_NE(summary.message.find(pattern), std::string::npos) << summary.message;
    EXPECT_EQ(x, before);
    return true;
  }

  // Solves A x = b from the zero guess and checks convergence, the reported residual against a
  // recomputed one, and the error against the reference through ||e|| <= ||r_total|| / lambda_min.
  void CheckAgainstReference(const SparseMatrix& matrix, double min_eigenvalue_lower_bound,
                             uint64_t seed) {
    if (RejectsUnsupportedPattern(matrix)) return;
    const int n = static_cast<int>(matrix.rows());
    std::srand(static_cast<unsigned>(seed));
    const Vector rhs = Vector::Random(n);
    SparseMatrixOperator op(matrix);
    Vector x = Vector::Zero(n);
    auto solver = MakeSolver();
    const SolveSummary summary = solver->Solve(op, rhs, Criteria(), &x);
    ASSERT_TRUE(summary.IsConverged()) << summary.BriefReport();
    const double residual = TrueResidual(matrix, rhs, x);
    EXPECT_LE(residual, kRelativeTolerance * rhs.norm() * (1 + kThresholdSlack))
        << summary.BriefReport();
    EXPECT_NEAR(summary.final_residual_norm, residual, kResidualRecomputationTolerance * rhs.norm());
    Vector reference;
    double reference_residual;
    if (n <= 600) {
      reference = DenseReference(matrix, rhs);
    } else {
      reference = Vector::Zero(n);
      CholmodSolver cholmod;
      ASSERT_TRUE(cholmod.Solve(op, rhs, Criteria(0, 1e-12), &reference).IsConverged());
    }
    reference_residual = TrueResidual(matrix, rhs, reference);
    const double error_bound = (residual + reference_residual) / min_eigenvalue_lower_bound;
    EXPECT_LE((x - reference).norm(), error_bound * (1 + kThresholdSlack) + 1e-14)
        << summary.BriefReport();
  }
};

TYPED_TEST_SUITE_P(SolverConformanceTest);

TYPED_TEST_P(SolverConformanceTest, ZeroRhsGivesZeroSolution) {
  const auto system = testing::MakeRandomSpdSystem({.size = 50, .seed = 3});
  SparseMatrixOperator op(system.matrix);
  Vector x = Vector::Random(50);
  const SolveSummary summary =
      this->MakeSolver()->Solve(op, Vector::Zero(50), this->Criteria(), &x);
  EXPECT_TRUE(summary.IsConverged()) << summary.BriefReport();
  EXPECT_TRUE(x.isZero(0.0));
  EXPECT_EQ(summary.final_residual_norm, 0.0);
}

TYPED_TEST_P(SolverConformanceTest, ExactGuessTakesZeroIterations) {
  const auto system = testing::MakeRandomSpdSystem({.size = 80, .scale_spread = 10, .seed = 4});
  if (this->RejectsUnsupportedPattern(system.matrix)) return;
  SparseMatrixOperator op(system.matrix);
  const Vector rhs = Vector::LinSpaced(80, -1.0, 2.0);
  Vector x = DenseReference(system.matrix, rhs);
  const Vector exact = x;
  const SolveSummary summary = this->MakeSolver()->Solve(op, rhs, this->Criteria(), &x);
  EXPECT_TRUE(summary.IsConverged()) << summary.BriefReport();
  EXPECT_EQ(summary.num_iterations, 0) << summary.BriefReport();
  EXPECT_LE((x - exact).norm(), kExactGuessAgreement * exact.norm());
}

TYPED_TEST_P(SolverConformanceTest, AgreesWithReferenceOnWellConditionedSystems) {
  for (int size : {1, 2, 7, 60, 500, 5000}) {
    SCOPED_TRACE("size " + std::to_string(size));
    const auto system = testing::MakeRandomSpdSystem({.size = size, .seed = 10u + size});
    this->CheckAgainstReference(system.matrix, system.min_eigenvalue_lower_bound, size);
  }
}

TYPED_TEST_P(SolverConformanceTest, AgreesWithReferenceOnBadlyScaledSystems) {
  // D in [1/30, 30]: condition numbers of 1e6 and more, mostly row scaling as in rods.
  for (int size : {1, 2, 7, 60, 500, 5000}) {
    SCOPED_TRACE("size " + std::to_string(size));
    const auto system =
        testing::MakeRandomSpdSystem({.size = size, .scale_spread = 30, .seed = 20u + size});
    this->CheckAgainstReference(system.matrix, system.min_eigenvalue_lower_bound, size);
  }
}

TYPED_TEST_P(SolverConformanceTest, AgreesWithReferenceOnRigidBodyChains) {
  // Block-tridiagonal 6x6 systems of the rod's shape: condition numbers 1e5 to 1e7.
  for (int num_joints : {1, 5, 30}) {
    SCOPED_TRACE("joints " + std::to_string(num_joints));
    const SparseMatrix matrix =
        testing::MakeRigidBodyChainSystem({.num_joints = num_joints, .seed = 30u + num_joints});
    const double min_eigenvalue =
        Eigen::SelfAdjointEigenSolver<Matrix>(Matrix(matrix)).eigenvalues().minCoeff();
    ASSERT_GT(min_eigenvalue, 0.0);
    this->CheckAgainstReference(matrix, min_eigenvalue, num_joints);
  }
}

TYPED_TEST_P(SolverConformanceTest, AgreesWithReferenceOnRigidBodyTreesAndLoops) {
  // Trees of rigid bodies (the blocks acting on one body form a clique: loop-free, not block
  // tridiagonal) and the same trees closed by one more joint (a loop), of the rod's conditioning.
  // Every solver that is not restricted to chains must solve the trees; a solver restricted to
  // loop-free blocks must reject the loops, naming the pattern.
  // Sizes whose closing joint makes a loop of the block pattern (see close_loop).
  for (int branching : {2, 3}) {
    for (bool close_loop : {false, true}) {
      for (int num_joints : close_loop ? std::vector<int>{16, 40} : std::vector<int>{2, 16, 40}) {
        SCOPED_TRACE("branching " + std::to_string(branching) + ", joints " +
                     std::to_string(num_joints) + (close_loop ? ", closed" : ""));
        const SparseMatrix matrix = testing::MakeRigidBodyChainSystem(
            {.num_joints = num_joints, .seed = 40u + num_joints, .branching = branching,
             .close_loop = close_loop});
        ASSERT_EQ(IsLoopFreeBlocks6(matrix), !close_loop);
        ASSERT_FALSE(IsBlockTridiagonal6(matrix) && num_joints > branching);
        if (this->MakeSolver()->requirements().needs_loop_free_blocks) {
          ASSERT_EQ(this->SupportsPattern(matrix), !close_loop);
        }
        const double min_eigenvalue =
            Eigen::SelfAdjointEigenSolver<Matrix>(Matrix(matrix)).eigenvalues().minCoeff();
        ASSERT_GT(min_eigenvalue, 0.0);
        this->CheckAgainstReference(matrix, min_eigenvalue, num_joints);
      }
    }
  }
}

TYPED_TEST_P(SolverConformanceTest, InvalidInputLeavesGuessUntouched) {
  const auto system = testing::MakeRandomSpdSystem({.size = 20, .seed = 5});
  SparseMatrixOperator op(system.matrix);
  Vector x = Vector::Random(20);
  const Vector before = x;
  const Vector wrong_rhs = Vector::Ones(19);
  const SolveSummary summary = this->MakeSolver()->Solve(op, wrong_rhs, this->Criteria(), &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("rhs"), std::string::npos) << summary.message;
  EXPECT_EQ(x, before);
}

TYPED_TEST_P(SolverConformanceTest, RhsIsNotModified) {
  const auto system = testing::MakeRandomSpdSystem({.size = 40, .seed = 6});
  SparseMatrixOperator op(system.matrix);
  const Vector rhs = Vector::Random(40);
  Vector rhs_copy = rhs;
  Vector x = Vector::Zero(40);
  this->MakeSolver()->Solve(op, rhs_copy, this->Criteria(), &x);
  EXPECT_EQ(rhs_copy, rhs);
}

TYPED_TEST_P(SolverConformanceTest, ExhaustedBudgetReportsMaxIterations) {
  if (!this->Iterative()) GTEST_SKIP() << "direct solvers have no iteration budget";
  // A random sparse pattern: incomplete Cholesky is exact (no fill is dropped) on block-tridiagonal
  // chains, so those would converge in one iteration.
  const SparseMatrix matrix =
      testing::MakeRandomSpdSystem({.size = 400, .scale_spread = 30, .seed = 7}).matrix;
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::Ones(matrix.rows());
  Vector x = Vector::Zero(matrix.rows());
  const SolveSummary summary =
      this->MakeSolver()->Solve(op, rhs, this->Criteria(/*max_num_iterations=*/2, 1e-14), &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kMaxIterations) << summary.BriefReport();
  EXPECT_EQ(summary.num_iterations, 2);
  EXPECT_GT(summary.final_residual_norm, summary.tolerance);
  EXPECT_TRUE(x.allFinite());
  EXPECT_NEAR(summary.final_residual_norm, TrueResidual(matrix, rhs, x),
              kResidualRecomputationTolerance * rhs.norm());
}

TYPED_TEST_P(SolverConformanceTest, NonFiniteInputIsReportedNotPropagated) {
  const auto system = testing::MakeRandomSpdSystem({.size = 30, .seed = 8});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {nan, inf}) {
    SparseMatrix matrix = system.matrix;
    matrix.valuePtr()[5] = bad;
    SparseMatrixOperator bad_op(matrix);
    Vector x = Vector::Zero(30);
    SolveSummary summary =
        this->MakeSolver()->Solve(bad_op, Vector::Ones(30), this->Criteria(), &x);
    EXPECT_TRUE(summary.termination_type == TerminationType::kInvalidInput ||
                summary.termination_type == TerminationType::kNumericalFailure);
    EXPECT_NE(summary.message.find("matrix"), std::string::npos) << summary.message;
    EXPECT_TRUE(x.allFinite());

    SparseMatrixOperator op(system.matrix);
    Vector rhs = Vector::Ones(30);
    rhs[3] = bad;
    summary = this->MakeSolver()->Solve(op, rhs, this->Criteria(), &x);
    EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
    EXPECT_NE(summary.message.find("rhs"), std::string::npos) << summary.message;
    EXPECT_TRUE(x.allFinite());

    Vector guess = Vector::Zero(30);
    guess[4] = bad;
    summary = this->MakeSolver()->Solve(op, Vector::Ones(30), this->Criteria(), &guess);
    if (this->Iterative()) {
      EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
      EXPECT_NE(summary.message.find("guess"), std::string::npos) << summary.message;
    } else if (this->SupportsPattern(system.matrix)) {
      EXPECT_TRUE(summary.IsConverged()) << "a direct solver ignores the guess";
      EXPECT_TRUE(guess.allFinite());
    } else {
      // This random pattern is not one the solver takes: rejected, the guess left as it was.
      EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput) << summary.message;
    }
  }
}

TYPED_TEST_P(SolverConformanceTest, IndefiniteMatrixNeverReportsAFalseConvergence) {
  // A symmetric indefinite matrix: a solver may fail or may (Gauss-Seidel on a diagonally dominant
  // matrix) converge, but a reported convergence must be real and x must stay finite.
  SparseMatrix matrix = testing::MakeRandomSpdSystem({.size = 30, .seed = 9}).matrix;
  matrix.coeffRef(7, 7) = -matrix.coeff(7, 7);
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::Ones(30);
  Vector x = Vector::Zero(30);
  const SolveSummary summary = this->MakeSolver()->Solve(op, rhs, this->Criteria(), &x);
  EXPECT_TRUE(x.allFinite());
  EXPECT_FALSE(summary.message.empty());
  if (summary.IsConverged()) {
    EXPECT_LE(TrueResidual(matrix, rhs, x), summary.tolerance * (1 + kThresholdSlack));
  } else {
    EXPECT_NE(summary.termination_type, TerminationType::kMaxIterations)
        << "an indefinite system must be detected, not iterated on until the budget ends: "
        << summary.BriefReport();
  }
}

TYPED_TEST_P(SolverConformanceTest, MatrixFreeOperatorGivesTheSameSolutionOrAClearError) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 10, .seed = 11});
  const int n = static_cast<int>(matrix.rows());
  SparseMatrixOperator sparse_op(matrix);
  FunctionOperator free_op(
      n, [&](const Eigen::Ref<const Vector>& in, Eigen::Ref<Vector> out) { out = matrix * in; },
      [&](Vector* d) { *d = matrix.diagonal(); },
      [&](int block_size, std::vector<Matrix>* blocks) {
        ExtractBlockDiagonal(matrix, block_size, blocks);
        return true;
      });
  const Vector rhs = Vector::LinSpaced(n, 1.0, 2.0);
  Vector x_sparse = Vector::Zero(n), x_free = Vector::Zero(n);
  const SolveSummary sparse_summary =
      this->MakeSolver()->Solve(sparse_op, rhs, this->Criteria(), &x_sparse);
  const SolveSummary free_summary =
      this->MakeSolver()->Solve(free_op, rhs, this->Criteria(), &x_free);
  ASSERT_TRUE(sparse_summary.IsConverged()) << sparse_summary.BriefReport();
  const SolverRequirements requirements = this->MakeSolver()->requirements();
  if (!requirements.needs_matrix_entries && !this->PatternRestricted()) {
    EXPECT_TRUE(free_summary.IsConverged()) << free_summary.BriefReport();
    EXPECT_EQ(free_summary.num_iterations, sparse_summary.num_iterations);
    EXPECT_LE((x_free - x_sparse).norm(), 1e-10 * x_sparse.norm());
  } else if (requirements.needs_matrix_entries) {
    EXPECT_EQ(free_summary.termination_type, TerminationType::kInvalidInput);
    EXPECT_NE(free_summary.message.find("matrix-free"), std::string::npos)
        << free_summary.message;
  } else {
    // A pattern-restricted solver that reads its operator's own blocks may reject an operator
    // that has neither blocks nor entries; it must say so as invalid input.
    EXPECT_TRUE(free_summary.IsConverged() ||
                free_summary.termination_type == TerminationType::kInvalidInput)
        << free_summary.BriefReport();
  }
}


TYPED_TEST_P(SolverConformanceTest, SolvingInPlaceOfTheRhsIsRejected) {
  const auto system = testing::MakeRandomSpdSystem({.size = 25, .seed = 12});
  SparseMatrixOperator op(system.matrix);
  Vector b = Vector::LinSpaced(25, 1.0, 2.0);
  const Vector before = b;
  const SolveSummary summary = this->MakeSolver()->Solve(op, b, this->Criteria(), &b);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("alias"), std::string::npos) << summary.message;
  EXPECT_EQ(b, before);
}

TYPED_TEST_P(SolverConformanceTest, UncompressedMatrixIsRejected) {
  SparseMatrix matrix(3, 3);
  matrix.reserve(Eigen::VectorXi::Constant(3, 2));
  for (int i = 0; i < 3; ++i) matrix.insert(i, i) = 2.0;
  ASSERT_FALSE(matrix.isCompressed());
  SparseMatrixOperator op(matrix);
  Vector x = Vector::Zero(3);
  const SolveSummary summary =
      this->MakeSolver()->Solve(op, Vector::Ones(3), this->Criteria(), &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("compressed"), std::string::npos) << summary.message;
}

TYPED_TEST_P(SolverConformanceTest, AbsoluteToleranceAloneStopsTheSolve) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 20, .seed = 13});
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::Ones(matrix.rows());
  const double absolute_tolerance = 1e-7 * rhs.norm();
  Vector x = Vector::Zero(matrix.rows());
  const SolveSummary summary = this->MakeSolver()->Solve(
      op, rhs, this->Criteria(TypeParam::kMaxIterations, 0.0, absolute_tolerance), &x);
  EXPECT_TRUE(summary.IsConverged()) << summary.BriefReport();
  EXPECT_EQ(summary.tolerance, absolute_tolerance);
  EXPECT_LE(TrueResidual(matrix, rhs, x), absolute_tolerance * (1 + kThresholdSlack));
}

TYPED_TEST_P(SolverConformanceTest, ZeroBudgetOnlyEvaluatesTheGuess) {
  if (!this->Iterative()) GTEST_SKIP() << "direct solvers have no iteration budget";
  const auto system = testing::MakeRandomSpdSystem({.size = 30, .seed = 14});
  SparseMatrixOperator op(system.matrix);
  const Vector rhs = Vector::Ones(30);
  Vector x = Vector::Constant(30, 0.1);
  const Vector guess = x;
  const SolveSummary summary =
      this->MakeSolver()->Solve(op, rhs, this->Criteria(/*max_num_iterations=*/0), &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kMaxIterations) << summary.BriefReport();
  EXPECT_EQ(summary.num_iterations, 0);
  EXPECT_EQ(x, guess);
  EXPECT_EQ(summary.final_residual_norm, summary.initial_residual_norm);
}

TYPED_TEST_P(SolverConformanceTest, EmptySystemConverges) {
  SparseMatrix matrix(0, 0);
  matrix.makeCompressed();
  SparseMatrixOperator op(matrix);
  Vector x;
  const SolveSummary summary = this->MakeSolver()->Solve(op, Vector(), this->Criteria(), &x);
  EXPECT_TRUE(summary.IsConverged()) << summary.BriefReport();
  EXPECT_EQ(x.size(), 0);
}

REGISTER_TYPED_TEST_SUITE_P(SolverConformanceTest, ZeroRhsGivesZeroSolution,
                            ExactGuessTakesZeroIterations,
                            AgreesWithReferenceOnWellConditionedSystems,
                            AgreesWithReferenceOnBadlyScaledSystems,
                            AgreesWithReferenceOnRigidBodyChains,
                            AgreesWithReferenceOnRigidBodyTreesAndLoops,
                            InvalidInputLeavesGuessUntouched, RhsIsNotModified,
                            ExhaustedBudgetReportsMaxIterations,
                            NonFiniteInputIsReportedNotPropagated,
                            IndefiniteMatrixNeverReportsAFalseConvergence,
                            MatrixFreeOperatorGivesTheSameSolutionOrAClearError,
                            SolvingInPlaceOfTheRhsIsRejected, UncompressedMatrixIsRejected,
                            AbsoluteToleranceAloneStopsTheSolve, ZeroBudgetOnlyEvaluatesTheGuess,
                            EmptySystemConverges);

}  // namespace warmstart::conformance
