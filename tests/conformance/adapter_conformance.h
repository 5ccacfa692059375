// The adapter conformance suite: properties every adapter's projection problems must have so that
// solvers and warm starts can be benchmarked and learned on them. Instantiate with a traits type:
//   static std::vector<AdapterProblem> MakeProblems(unsigned seed);  // deterministic in seed
// It knows no adapter: each adapter's test instantiates it with systems recorded from its own
// simulations (tests/rod, tests/springs).
#pragma once

#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "warmstart/conjugate_gradient.h"
#include "warmstart/linear_operator.h"
#include "warmstart/classical_warm_starts.h"
#include "warmstart/solve_with_warm_start.h"
#include "warmstart/unknown_layout.h"
#include "warmstart/warm_start.h"

namespace conformance {

struct AdapterProblem {
  warmstart::SparseMatrix matrix;
  warmstart::Vector rhs;
  int num_graph_unknowns = 0;  ///< Unknowns the adapter's graph encoding outputs for this system.
  /// The operator's layout() as the solvers saw it; leave empty (no blocks) if the adapter's
  /// operator gives none.
  warmstart::UnknownLayout layout;
};

// The residual is recomputed from x by every solver; a fresh recomputation differs by rounding in
// the matrix-vector product only (n eps ||A|| ||x||), far below this fraction of ||b||.
constexpr double kResidualRecomputationTolerance = 1e-9;
constexpr double kColdSolveTolerance = 1e-8;
constexpr int kColdSolveBudget = 20000;

template <typename Traits>
class AdapterConformanceTest : public ::testing::Test {};

TYPED_TEST_SUITE_P(AdapterConformanceTest);

TYPED_TEST_P(AdapterConformanceTest, ProblemsAreDeterministic) {
  const std::vector<AdapterProblem> first = TypeParam::MakeProblems(1);
  const std::vector<AdapterProblem> second = TypeParam::MakeProblems(1);
  ASSERT_FALSE(first.empty());
  ASSERT_EQ(first.size(), second.size());
  for (size_t i = 0; i < first.size(); ++i) {
    EXPECT_EQ(first[i].rhs, second[i].rhs) << "problem " << i;
    EXPECT_EQ(warmstart::Matrix(first[i].matrix), warmstart::Matrix(second[i].matrix))
        << "problem " << i;
  }
}

TYPED_TEST_P(AdapterConformanceTest, ColdSolveConvergesAndReportsTheTrueResidual) {
  for (unsigned seed : {1u, 2u}) {
    for (const AdapterProblem& problem : TypeParam::MakeProblems(seed)) {
      const warmstart::SparseMatrixOperator op(problem.matrix);
      warmstart::Vector x = warmstart::Vector::Zero(problem.rhs.size());
      const warmstart::SolveSummary summary = warmstart::SolveConjugateGradient(
          {}, {kColdSolveBudget, kColdSolveTolerance, 0.0}, op, problem.rhs, &x);
      EXPECT_TRUE(summary.IsConverged()) << summary.BriefReport();
      const double residual = (problem.rhs - problem.matrix * x).norm();
      EXPECT_NEAR(summary.final_residual_norm, residual,
                  kResidualRecomputationTolerance * problem.rhs.norm());
    }
  }
}

TYPED_TEST_P(AdapterConformanceTest, NonFiniteGuessIsRejectedAndTheSolveStillConverges) {
  class NonFiniteWarmStart final : public warmstart::WarmStart {
   public:
    std::string Name() const override { return "non_finite"; }

   protected:
    void DoPredictGuess(const warmstart::LinearOperator&, const warmstart::Vector&,
                        warmstart::Vector* guess) override {
      guess->setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  };
  const AdapterProblem problem = TypeParam::MakeProblems(3).front();
  const warmstart::SparseMatrixOperator op(problem.matrix);
  warmstart::ConjugateGradientSolver solver;
  NonFiniteWarmStart warm_start;
  warmstart::Vector x = warmstart::Vector::Zero(problem.rhs.size());
  const warmstart::SolveSummary summary = warmstart::SolveWithWarmStart(
      solver, warm_start, op, problem.rhs, {kColdSolveBudget, kColdSolveTolerance, 0.0}, &x);
  EXPECT_EQ(summary.guess_status, warmstart::GuessStatus::kRejectedNonFinite);
  EXPECT_TRUE(summary.IsConverged()) << summary.BriefReport();
  EXPECT_TRUE(x.allFinite());
}

TYPED_TEST_P(AdapterConformanceTest, GraphEncodingMatchesTheUnknowns) {
  for (const AdapterProblem& problem : TypeParam::MakeProblems(4)) {
    EXPECT_EQ(problem.num_graph_unknowns, problem.rhs.size());
    EXPECT_EQ(problem.matrix.rows(), problem.rhs.size());
    EXPECT_EQ(problem.matrix.cols(), problem.rhs.size());
  }
}

// A layout, where the adapter gives one, must describe exactly the system's unknowns, and keyed
// warm starts must carry a solution over by it: the previous solution, remembered with the
// layout, is matched block for block in a system with the same layout.
TYPED_TEST_P(AdapterConformanceTest, LayoutDescribesTheUnknownsAndCarriesSolutionsOver) {
  int num_with_layout = 0;
  for (const AdapterProblem& problem : TypeParam::MakeProblems(5)) {
    if (problem.layout.num_blocks() == 0) continue;  // the adapter gives no layout
    ++num_with_layout;
    const int n = static_cast<int>(problem.rhs.size());
    std::string error;
    EXPECT_TRUE(problem.layout.IsValid(n, &error)) << error;
    class KeyedOperator final : public warmstart::LinearOperator {
     public:
      explicit KeyedOperator(const AdapterProblem& p) : problem_(p), matrix_(p.matrix) {}
      int rows() const override { return matrix_.rows(); }
      int cols() const override { return matrix_.cols(); }
      void Apply(const Eigen::Ref<const warmstart::Vector>& x,
                 Eigen::Ref<warmstart::Vector> y) const override {
        matrix_.Apply(x, y);
      }
      const warmstart::UnknownLayout* layout() const override { return &problem_.layout; }

     private:
      const AdapterProblem& problem_;
      warmstart::SparseMatrixOperator matrix_;
    };
    const KeyedOperator op(problem);
    warmstart::PreviousSolutionWarmStart previous;
    const warmstart::Vector solution = warmstart::Vector::LinSpaced(n, -1.0, 1.0);
    previous.ObserveSolution(op, problem.rhs, solution);
    warmstart::Vector guess;
    previous.PredictGuess(op, problem.rhs, &guess);
    EXPECT_EQ(previous.last_num_matched_blocks(), problem.layout.num_blocks());
    EXPECT_EQ(guess, solution);
  }
  if (num_with_layout == 0) GTEST_SKIP() << "the adapter's problems carry no layout";
}

REGISTER_TYPED_TEST_SUITE_P(AdapterConformanceTest, ProblemsAreDeterministic,
                            ColdSolveConvergesAndReportsTheTrueResidual,
                            NonFiniteGuessIsRejectedAndTheSolveStillConverges,
                            GraphEncodingMatchesTheUnknowns,
                            LayoutDescribesTheUnknownsAndCarriesSolutionsOver);

}  // namespace conformance
