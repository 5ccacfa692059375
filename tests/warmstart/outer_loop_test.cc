// The generic outer loop on a small nonlinear problem (x_i^3 + x_i = c_i, Newton): it solves each
// linearisation with the given solver, policy and warm start, stops at the violation tolerance,
// and counts what it did.
#include "warmstart/outer_loop.h"

#include <gtest/gtest.h>

#include <cmath>

#include "warmstart/classical_warm_starts.h"
#include "warmstart/conjugate_gradient.h"

namespace warmstart {
namespace {

// F(x) = x^3 + x - c componentwise; the Jacobian diag(3 x^2 + 1) is SPD.
class CubicProblem final : public LinearizedProblem {
 public:
  explicit CubicProblem(Vector c) : c_(std::move(c)), x_(Vector::Zero(c_.size())) {}
  void Linearize(int outer_iteration) override {
    linearized_.push_back(outer_iteration);
    jacobian_.resize(x_.size(), x_.size());
    std::vector<Eigen::Triplet<double, int>> diagonal;
    for (Eigen::Index i = 0; i < x_.size(); ++i) {
      diagonal.emplace_back(static_cast<int>(i), static_cast<int>(i), 3 * x_[i] * x_[i] + 1);
    }
    jacobian_.setFromTriplets(diagonal.begin(), diagonal.end());
    rhs_ = -(x_.array().cube() + x_.array() - c_.array()).matrix();
    op_ = std::make_unique<SparseMatrixOperator>(jacobian_);
  }
  const LinearOperator& system() const override { return *op_; }
  const Vector& rhs() const override { return rhs_; }
  double Violation() const override { return rhs_.lpNorm<Eigen::Infinity>(); }
  void ApplyCorrection(const Vector& correction) override { x_ += correction; }
  void AfterCorrection(int outer_iteration) override { after_.push_back(outer_iteration); }
  const Vector& x() const { return x_; }
  std::vector<int> linearized_, after_;

 private:
  Vector c_, x_, rhs_;
  SparseMatrix jacobian_;
  std::unique_ptr<SparseMatrixOperator> op_;
};

TEST(OuterLoopTest, NewtonConvergesQuadraticallyAndStopsAtTheTolerance) {
  CubicProblem problem(Vector::LinSpaced(5, 1.0, 10.0));
  ConjugateGradientSolver solver;
  PerSystemStopping stopping(1e-12, 100);
  ZeroWarmStart zero;
  OuterLoopOptions options;
  options.max_num_outer_iterations = 50;
  options.violation_tolerance = 1e-10;
  OuterLoop loop;
  const OuterLoopSummary summary = loop.Run(problem, solver, zero, stopping, options);
  EXPECT_TRUE(summary.reached_violation_tolerance);
  EXPECT_LT(summary.num_outer_iterations, 50);
  EXPECT_EQ(summary.num_failed_solves, 0);
  EXPECT_EQ(summary.num_unconverged_solves, 0);
  ASSERT_EQ(static_cast<int>(summary.rhs_norms.size()), summary.num_outer_iterations);
  // The last linearisation is where the violation was found below the tolerance: one more
  // Linearize than solves; AfterCorrection follows every solve.
  EXPECT_EQ(static_cast<int>(problem.linearized_.size()), summary.num_outer_iterations + 1);
  EXPECT_EQ(static_cast<int>(problem.after_.size()), summary.num_outer_iterations);
  // Quadratic convergence near the root: ||b_{j+1}|| <= C ||b_j||^2 once ||b_j|| < 1.
  const std::vector<double>& norms = summary.rhs_norms;
  for (size_t j = 1; j < norms.size(); ++j) {
    if (norms[j - 1] < 1e-2) {
      EXPECT_LT(norms[j], 10 * norms[j - 1] * norms[j - 1]) << j;
    }
  }
  const Vector x = problem.x();
  EXPECT_LT((x.array().cube() + x.array() - Vector::LinSpaced(5, 1.0, 10.0).array()).abs().maxCoeff(),
            1e-10);
}

TEST(OuterLoopTest, WithoutATolerancePlainKIterationsRunAndTheWarmStartSeesEachOne) {
  class CountingWarmStart final : public WarmStart {
   public:
    std::string Name() const override { return "counting"; }
    std::vector<int> begun;

   protected:
    void DoBeginOuterIteration(int j) override { begun.push_back(j); }
    void DoPredictGuess(const LinearOperator&, const Vector&, Vector* guess) override {
      guess->setZero();
    }
  };
  CubicProblem problem(Vector::Constant(3, 2.0));
  ConjugateGradientSolver solver;
  PerStepStopping stopping(1e-8, 100);
  CountingWarmStart warm_start;
  OuterLoopOptions options;
  options.max_num_outer_iterations = 3;
  OuterLoop loop;
  const OuterLoopSummary summary = loop.Run(problem, solver, warm_start, stopping, options);
  EXPECT_EQ(summary.num_outer_iterations, 3);
  EXPECT_FALSE(summary.reached_violation_tolerance);
  EXPECT_EQ(warm_start.begun, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(problem.linearized_, (std::vector<int>{0, 1, 2}));
}

TEST(OuterLoopTest, AnInvalidSolveIsCountedAndAppliesNothing) {
  // A criteria budget of 0 from the policy makes CG report max_iterations (usable, nothing moved);
  // an operator of the wrong size would be invalid: here the policy asks for an invalid rtol.
  class InvalidStopping final : public InnerStopping {
   public:
    void Begin() override {}
    StoppingCriteria Next(int, double) override { return {10, 2.0, 0.0}; }  // rtol out of range
    std::string Name() const override { return "invalid"; }
  };
  CubicProblem problem(Vector::Constant(3, 2.0));
  ConjugateGradientSolver solver;
  InvalidStopping stopping;
  ZeroWarmStart zero;
  OuterLoopOptions options;
  options.max_num_outer_iterations = 2;
  OuterLoop loop;
  const OuterLoopSummary summary = loop.Run(problem, solver, zero, stopping, options);
  EXPECT_EQ(summary.num_failed_solves, 2);
  EXPECT_EQ(summary.num_unconverged_solves, 2);
  EXPECT_EQ(summary.last_solve.termination_type, TerminationType::kInvalidInput);
  EXPECT_EQ(problem.x(), Vector::Zero(3)) << "nothing was applied";
}

TEST(OuterLoopTest, OptionsNameTheSceneKeys) {
  OuterLoopOptions options;
  options.max_num_outer_iterations = 0;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "outer_iterations: value 0 is out of range ([1, 1000], an integer)");
  options.max_num_outer_iterations = 4;
  options.violation_tolerance = -1;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("constraint_tolerance"), std::string::npos) << error;
}

}  // namespace
}  // namespace warmstart
