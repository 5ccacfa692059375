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

// A componentwise problem F(x) = 0 with Jacobian diag(F'(x)) (> 0, so CG applies), its residual
// at every iterate recorded.
class ScalarProblem : public LinearizedProblem {
 public:
  explicit ScalarProblem(Vector x0) : x_(std::move(x0)) {}
  virtual double F(double x, int i) const = 0;
  virtual double DF(double x, int i) const = 0;
  void Evaluate(int iterate) override {
    evaluated_.push_back(iterate);
    rhs_.resize(x_.size());
    for (Eigen::Index i = 0; i < x_.size(); ++i) rhs_[i] = -F(x_[i], static_cast<int>(i));
  }
  void Linearize(int outer_iteration) override {
    linearized_.push_back(outer_iteration);
    jacobian_.resize(x_.size(), x_.size());
    std::vector<Eigen::Triplet<double, int>> diagonal;
    for (Eigen::Index i = 0; i < x_.size(); ++i) {
      diagonal.emplace_back(static_cast<int>(i), static_cast<int>(i),
                            DF(x_[i], static_cast<int>(i)));
    }
    jacobian_.setFromTriplets(diagonal.begin(), diagonal.end());
    op_ = std::make_unique<SparseMatrixOperator>(jacobian_);
  }
  const LinearOperator& system() const override { return *op_; }
  const Vector& rhs() const override { return rhs_; }
  double Violation() const override { return rhs_.lpNorm<Eigen::Infinity>(); }
  void ApplyCorrection(const Vector& correction) override { x_ += correction; }
  bool SupportsLineSearch() const override { return true; }
  void SaveIterate() override { saved_ = x_; }
  void RestoreIterate() override { x_ = saved_; }
  bool SupportsBestIterate() const override { return supports_best_; }
  void SaveBestIterate() override { best_ = x_; }
  void RestoreBestIterate() override { x_ = best_; }
  bool AfterCorrection(int outer_iteration) override {
    after_.push_back(outer_iteration);
    return false;
  }
  double InnerToleranceCap(double violation_tolerance) const override {
    return cap_ ? 0.5 * violation_tolerance : LinearizedProblem::InnerToleranceCap(0);
  }
  const Vector& x() const { return x_; }
  std::vector<int> evaluated_, linearized_, after_;
  bool cap_ = true;
  bool supports_best_ = false;

 protected:
  Vector x_;

 private:
  Vector saved_, best_, rhs_;
  SparseMatrix jacobian_;
  std::unique_ptr<SparseMatrixOperator> op_;
};

// F(x) = x^3 + x - c componentwise; the Jacobian diag(3 x^2 + 1) is SPD.
class CubicProblem final : public ScalarProblem {
 public:
  explicit CubicProblem(Vector c) : ScalarProblem(Vector::Zero(c.size())), c_(std::move(c)) {}
  double F(double x, int i) const override { return x * x * x + x - c_[i]; }
  double DF(double x, int) const override { return 3 * x * x + 1; }

 private:
  Vector c_;
};

// F(x) = atan(x): Newton's textbook failure. From |x_0| > 1.39 the full steps overshoot and
// |x| grows without bound; halving them converges.
class ArctanProblem : public ScalarProblem {
 public:
  explicit ArctanProblem(double x0) : ScalarProblem(Vector::Constant(1, x0)) {}
  double F(double x, int) const override { return std::atan(x); }
  double DF(double x, int) const override { return 1.0 / (1.0 + x * x); }
};

// F(x) = -x with a Jacobian of +1: every correction points uphill, so no step length helps.
class UphillProblem final : public ScalarProblem {
 public:
  UphillProblem() : ScalarProblem(Vector::Constant(1, 1.0)) {}
  double F(double x, int) const override { return -x; }
  double DF(double, int) const override { return 1.0; }
};

// F(x) = x with a quasi-Newton Jacobian that changes per outer iteration (2, then 0.5 / 1.3, then
// 1): the full steps take |F| from 1 to 0.5, up to 0.8 (still below the first), then to 0 —
// a residual that is not monotone but converges, as the rods' lagged-Jacobian iteration does.
class NonMonotoneProblem final : public ScalarProblem {
 public:
  NonMonotoneProblem() : ScalarProblem(Vector::Constant(1, 1.0)) {}
  double F(double x, int) const override { return x; }
  double DF(double, int) const override {
    const int j = linearized_.back();
    return j == 0 ? 2.0 : j == 1 ? 0.5 / 1.3 : 1.0;
  }
};

// ArctanProblem whose PrepareCorrection replaces the solve's correction by a longer vector (the
// correction, then a marker 1), as a contact problem replaces it by its complementary one: the
// loop must apply that, scaled as a whole by the line search.
class PreparedArctanProblem final : public ArctanProblem {
 public:
  explicit PreparedArctanProblem(double x0) : ArctanProblem(x0) {}
  void PrepareCorrection(Vector* correction) override {
    ++num_prepared_;
    Vector prepared(correction->size() + 1);
    prepared << *correction, 1.0;
    *correction = prepared;
  }
  void ApplyCorrection(const Vector& correction) override {
    ASSERT_EQ(correction.size(), x_.size() + 1);
    steps_.push_back(correction[x_.size()]);  // the line search's step length
    x_ += correction.head(x_.size());
  }
  int num_prepared_ = 0;
  std::vector<double> steps_;
};

TEST(OuterLoopTest, APreparedCorrectionIsWhatTheLineSearchScalesAndApplies) {
  OuterLoopOptions options;
  options.max_num_outer_iterations = 30;
  options.violation_tolerance = 1e-12;
  options.line_search = true;
  ConjugateGradientSolver solver;
  PerSystemStopping stopping(1e-14, 10);
  ZeroWarmStart zero;
  OuterLoop loop;
  PreparedArctanProblem problem(3.0);  // plain Newton diverges from here (see below)
  const OuterLoopSummary summary = loop.Run(problem, solver, zero, stopping, options);
  EXPECT_TRUE(summary.reached_violation_tolerance);
  EXPECT_LT(std::abs(problem.x()[0]), 1e-12);
  EXPECT_EQ(problem.num_prepared_, summary.num_outer_iterations) << "once per outer iteration";
  EXPECT_EQ(static_cast<int>(problem.steps_.size()),
            summary.num_outer_iterations + summary.num_line_search_halvings);
  EXPECT_GT(summary.num_line_search_halvings, 0);
  for (double step : problem.steps_) {
    // 1, 1/2, 1/4, ...: the prepared vector scaled whole, marker included.
    EXPECT_EQ(step, std::exp2(std::round(std::log2(step))));
    EXPECT_LE(step, 1.0);
  }
}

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
  // One Linearize per solve, one Evaluate per iterate (the last found below the tolerance), and
  // AfterCorrection after every solve.
  EXPECT_EQ(static_cast<int>(problem.linearized_.size()), summary.num_outer_iterations);
  EXPECT_EQ(static_cast<int>(problem.evaluated_.size()), summary.num_outer_iterations + 1);
  EXPECT_EQ(static_cast<int>(problem.after_.size()), summary.num_outer_iterations);
  ASSERT_EQ(static_cast<int>(summary.violations.size()), summary.num_outer_iterations + 1);
  EXPECT_LT(summary.final_violation, 1e-10);
  EXPECT_EQ(summary.final_violation, summary.violations.back());
  EXPECT_EQ(summary.initial_violation, 10.0) << "F(0) = -c, max c = 10";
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
  EXPECT_FALSE(summary.reached_violation_tolerance) << "no tolerance, no convergence claim";
  EXPECT_EQ(warm_start.begun, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(problem.linearized_, (std::vector<int>{0, 1, 2}));
  // The iterate after the last correction is evaluated too: the summary knows where it ended.
  EXPECT_EQ(problem.evaluated_, (std::vector<int>{0, 1, 2, 3}));
  const double x = problem.x()[0];
  EXPECT_DOUBLE_EQ(summary.final_violation, std::abs(x * x * x + x - 2.0));
}

TEST(OuterLoopTest, TheCapComesFirstAndTheSummarySaysTheToleranceWasMissed) {
  CubicProblem problem(Vector::Constant(2, 50.0));
  ConjugateGradientSolver solver;
  PerSystemStopping stopping(1e-12, 100);
  ZeroWarmStart zero;
  OuterLoopOptions options;
  options.max_num_outer_iterations = 2;
  options.violation_tolerance = 1e-10;
  OuterLoop loop;
  const OuterLoopSummary summary = loop.Run(problem, solver, zero, stopping, options);
  EXPECT_EQ(summary.num_outer_iterations, 2);
  EXPECT_FALSE(summary.reached_violation_tolerance);
  EXPECT_GT(summary.final_violation, options.violation_tolerance);
  EXPECT_EQ(summary.violations.size(), 3u);
}

TEST(OuterLoopTest, LineSearchHalvesTheStepsThatWouldDivergeAndNewtonConverges) {
  constexpr double kStart = 3.0;  // |x_0| > 1.39: plain Newton diverges
  OuterLoopOptions options;
  options.max_num_outer_iterations = 30;
  options.violation_tolerance = 1e-12;
  ConjugateGradientSolver solver;
  PerSystemStopping stopping(1e-14, 10);
  ZeroWarmStart zero;
  OuterLoop loop;
  ArctanProblem plain(kStart);
  const OuterLoopSummary diverged = loop.Run(plain, solver, zero, stopping, options);
  EXPECT_FALSE(diverged.reached_violation_tolerance);
  EXPECT_GT(std::abs(plain.x()[0]), 1e6) << "the full steps overshoot further every time";
  options.line_search = true;
  ArctanProblem damped(kStart);
  const OuterLoopSummary summary = loop.Run(damped, solver, zero, stopping, options);
  EXPECT_TRUE(summary.reached_violation_tolerance);
  EXPECT_LT(std::abs(damped.x()[0]), 1e-12);
  EXPECT_GT(summary.num_line_search_halvings, 0);
  EXPECT_EQ(summary.num_failed_line_searches, 0);
  for (size_t j = 1; j < summary.violations.size(); ++j) {
    EXPECT_LT(summary.violations[j], summary.violations[j - 1]) << "the merit decreases: " << j;
  }
}

TEST(OuterLoopTest, ALineSearchWithMemoryLetsANonMonotoneIterationGoAndStillStopsDivergence) {
  OuterLoopOptions options;
  options.max_num_outer_iterations = 10;
  options.violation_tolerance = 1e-12;
  options.line_search = true;
  ConjugateGradientSolver solver;
  PerSystemStopping stopping(1e-14, 10);
  ZeroWarmStart zero;
  OuterLoop loop;
  // Memory 1 (monotone Armijo) halves the second correction, whose residual 0.8 exceeds 0.5.
  NonMonotoneProblem monotone;
  const OuterLoopSummary halved = loop.Run(monotone, solver, zero, stopping, options);
  EXPECT_GT(halved.num_line_search_halvings, 0);
  // Memory 3 compares 0.8 with max(1, 0.5): accepted, and the third step lands on 0.
  options.line_search_memory = 3;
  NonMonotoneProblem non_monotone;
  const OuterLoopSummary full = loop.Run(non_monotone, solver, zero, stopping, options);
  EXPECT_EQ(full.num_line_search_halvings, 0);
  ASSERT_EQ(full.violations.size(), 4u);
  EXPECT_NEAR(full.violations[1], 0.5, 1e-12);
  EXPECT_NEAR(full.violations[2], 0.8, 1e-12);
  EXPECT_TRUE(full.reached_violation_tolerance);
  // A correction that overshoots past every recent residual is still damped: Newton on atan
  // from 3 converges with memory 10 as with memory 1.
  options.line_search_memory = 10;
  options.max_num_outer_iterations = 30;
  ArctanProblem arctan(3.0);
  const OuterLoopSummary damped = loop.Run(arctan, solver, zero, stopping, options);
  EXPECT_TRUE(damped.reached_violation_tolerance);
  EXPECT_GT(damped.num_line_search_halvings, 0);
  EXPECT_LT(std::abs(arctan.x()[0]), 1e-12);
}

TEST(OuterLoopTest, AnUnconvergedSolveEndsAtItsBestIterateWhenTheProblemSupportsIt) {
  // NonMonotoneProblem's residuals 1, 0.5, 0.8 (memory 3 accepts the uphill step), stopped by a
  // cap of 2 before the step that lands on 0: the last iterate is worse than the one before.
  OuterLoopOptions options;
  options.max_num_outer_iterations = 2;
  options.violation_tolerance = 1e-12;
  options.line_search = true;
  options.line_search_memory = 3;
  ConjugateGradientSolver solver;
  PerSystemStopping stopping(1e-14, 10);
  ZeroWarmStart zero;
  OuterLoop loop;
  NonMonotoneProblem last;
  const OuterLoopSummary at_last = loop.Run(last, solver, zero, stopping, options);
  ASSERT_EQ(at_last.violations.size(), 3u);
  EXPECT_EQ(at_last.final_iterate, 2);
  EXPECT_NEAR(at_last.final_violation, 0.8, 1e-12);
  EXPECT_NEAR(std::abs(last.x()[0]), 0.8, 1e-12);
  NonMonotoneProblem best;
  best.supports_best_ = true;
  const OuterLoopSummary at_best = loop.Run(best, solver, zero, stopping, options);
  EXPECT_FALSE(at_best.reached_violation_tolerance);
  EXPECT_EQ(at_best.violations, at_last.violations);  // every iterate is still reported
  EXPECT_EQ(at_best.final_iterate, 1);
  EXPECT_NEAR(at_best.final_violation, 0.5, 1e-12);
  EXPECT_NEAR(std::abs(best.x()[0]), 0.5, 1e-12);  // the state is the best iterate's
  // A converged solve ends where it converged, and a fixed count (no tolerance) at its last
  // iterate: neither is moved.
  options.max_num_outer_iterations = 10;
  NonMonotoneProblem converged;
  converged.supports_best_ = true;
  const OuterLoopSummary done = loop.Run(converged, solver, zero, stopping, options);
  EXPECT_TRUE(done.reached_violation_tolerance);
  EXPECT_EQ(done.final_iterate, static_cast<int>(done.violations.size()) - 1);
  options.violation_tolerance = 0;
  options.max_num_outer_iterations = 2;
  NonMonotoneProblem fixed;
  fixed.supports_best_ = true;
  const OuterLoopSummary fixed_count = loop.Run(fixed, solver, zero, stopping, options);
  EXPECT_EQ(fixed_count.final_iterate, 2);
  EXPECT_NEAR(std::abs(fixed.x()[0]), 0.8, 1e-12);
}

TEST(OuterLoopTest, ALineSearchThatFindsNoDecreaseIsCountedAndKeepsTheBestTrial) {
  UphillProblem problem;
  ConjugateGradientSolver solver;
  PerSystemStopping stopping(1e-14, 10);
  ZeroWarmStart zero;
  OuterLoopOptions options;
  options.max_num_outer_iterations = 1;
  options.violation_tolerance = 1e-12;
  options.line_search = true;
  options.max_num_halvings = 4;
  OuterLoop loop;
  const OuterLoopSummary summary = loop.Run(problem, solver, zero, stopping, options);
  EXPECT_EQ(summary.num_failed_line_searches, 1);
  EXPECT_EQ(summary.num_line_search_halvings, 4);
  // dx = +1 from x = 1; the smallest trial, s = 1/16, is the least bad one.
  EXPECT_DOUBLE_EQ(problem.x()[0], 1.0 + 1.0 / 16);
  EXPECT_DOUBLE_EQ(summary.final_violation, 1.0 + 1.0 / 16);
  EXPECT_FALSE(summary.reached_violation_tolerance);
}

TEST(OuterLoopTest, AStalledIterationStopsAfterTheFailedLineSearchesInARowItWasGiven) {
  // Every correction of UphillProblem points uphill: each outer iteration's line search fails.
  // With max_consecutive_failed_line_searches = 3 the loop stops after 3 of its 20, says why,
  // and ends unconverged at its best iterate (the start); without it, all 20 run.
  ConjugateGradientSolver solver;
  PerSystemStopping stopping(1e-14, 10);
  ZeroWarmStart zero;
  OuterLoopOptions options;
  options.max_num_outer_iterations = 20;
  options.violation_tolerance = 1e-12;
  options.line_search = true;
  options.max_num_halvings = 4;
  OuterLoop loop;
  UphillProblem uncapped;
  const OuterLoopSummary full = loop.Run(uncapped, solver, zero, stopping, options);
  EXPECT_EQ(full.num_outer_iterations, 20);
  EXPECT_EQ(full.num_failed_line_searches, 20);
  EXPECT_FALSE(full.stalled);
  options.max_consecutive_failed_line_searches = 3;
  UphillProblem stopped;
  const OuterLoopSummary summary = loop.Run(stopped, solver, zero, stopping, options);
  EXPECT_EQ(summary.num_outer_iterations, 3);
  EXPECT_EQ(summary.num_failed_line_searches, 3);
  EXPECT_TRUE(summary.stalled);
  EXPECT_FALSE(summary.reached_violation_tolerance);
  EXPECT_EQ(summary.violations.size(), 4u);
}

TEST(OuterLoopTest, TheStallLimitLeavesAnIterationWhoseLineSearchesSucceedAlone) {
  // Newton on atan from x = 2 overshoots, so its line search halves steps, and none fails: the
  // limit never acts, and the run is the one without it, iterate for iterate.
  ConjugateGradientSolver solver;
  PerSystemStopping stopping(1e-14, 10);
  ZeroWarmStart zero;
  OuterLoopOptions options;
  options.max_num_outer_iterations = 30;
  options.violation_tolerance = 1e-12;
  options.line_search = true;
  OuterLoop loop;
  ArctanProblem plain(2.0);
  const OuterLoopSummary reference = loop.Run(plain, solver, zero, stopping, options);
  ASSERT_TRUE(reference.reached_violation_tolerance);
  ASSERT_GT(reference.num_line_search_halvings, 0) << "the case must exercise the line search";
  options.max_consecutive_failed_line_searches = 1;
  ArctanProblem limited(2.0);
  const OuterLoopSummary summary = loop.Run(limited, solver, zero, stopping, options);
  EXPECT_FALSE(summary.stalled);
  EXPECT_EQ(summary.violations, reference.violations);
  EXPECT_EQ(limited.x(), plain.x());
}

TEST(OuterLoopTest, TheInnerToleranceCapKeepsALooseAbsoluteTargetFromStallingNewton) {
  // per_step asks the later solves for rtol ||b_0|| = 1e-3 x 10 absolute; once the residual is
  // below that, a solve "converges" at once with dx = 0 and Newton stalls above 1e-10.
  OuterLoopOptions options;
  options.max_num_outer_iterations = 20;
  options.violation_tolerance = 1e-10;
  ConjugateGradientSolver solver;
  PerStepStopping stopping(1e-3, 100);
  ZeroWarmStart zero;
  OuterLoop loop;
  CubicProblem uncapped(Vector::Constant(3, 10.0));
  uncapped.cap_ = false;
  EXPECT_FALSE(loop.Run(uncapped, solver, zero, stopping, options).reached_violation_tolerance);
  CubicProblem capped(Vector::Constant(3, 10.0));
  EXPECT_TRUE(loop.Run(capped, solver, zero, stopping, options).reached_violation_tolerance);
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
  options.violation_tolerance = 1e-6;
  options.max_num_halvings = 0;
  EXPECT_TRUE(options.IsValid(&error)) << "halvings are checked only with the line search";
  options.line_search = true;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("line_search_halvings"), std::string::npos) << error;
  options.max_num_halvings = 8;
  options.max_consecutive_failed_line_searches = -1;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error,
            "max_consecutive_failed_line_searches: value -1 is out of range ([0, 1000], an "
            "integer)");
}

}  // namespace
}  // namespace warmstart
