// The generic outer loop (see outer_loop.h).
#include "warmstart/outer_loop.h"

#include <algorithm>

#include "internal/solve_checks.h"
#include "warmstart/solve_with_warm_start.h"

namespace warmstart {

const OptionSchema<OuterLoopOptions>& OuterLoopSchema() {
  using Options = OuterLoopOptions;
  static const OptionSchema<Options> schema = [] {
    OptionSchema<Options> s;
    s.Integer("outer_iterations", 1, 1000,
              [](Options& o) -> int& { return o.max_num_outer_iterations; },
              "outer (Newton-like) iterations per step, at most");
    s.Number("constraint_tolerance", NumberRange::NonNegative(), "",
             [](Options& o) -> double& { return o.violation_tolerance; },
             "stop the outer iterations once the violation is below it; 0: run them all");
    return s;
  }();
  return schema;
}

bool OuterLoopOptions::IsValid(std::string* error) const {
  return OuterLoopSchema().Validate(*this, "", error);
}

OuterLoopSummary OuterLoop::Run(LinearizedProblem& problem, LinearSolver& solver,
                                WarmStart& warm_start, InnerStopping& stopping,
                                const OuterLoopOptions& options) {
  OuterLoopSummary summary;
  stopping.Begin();
  const bool check_violation = options.violation_tolerance > 0;
  for (int j = 0; j < options.max_num_outer_iterations; ++j) {
    internal::Stopwatch linearize;
    problem.Linearize(j);
    summary.linearize_seconds += linearize.ElapsedSeconds();
    if (check_violation && problem.Violation() < options.violation_tolerance) {
      summary.reached_violation_tolerance = true;
      break;
    }
    const Vector& rhs = problem.rhs();
    const double rhs_norm = rhs.norm();
    summary.rhs_norms.push_back(rhs_norm);
    const StoppingCriteria criteria = stopping.Next(j, rhs_norm);
    warm_start.BeginOuterIteration(j);
    correction_.setZero(rhs.size());
    internal::Stopwatch solve;
    summary.last_solve = SolveWithWarmStart(solver, warm_start, problem.system(), rhs, criteria,
                                            &correction_, problem.CorrectionBounds());
    const double elapsed = solve.ElapsedSeconds();
    const double guess_seconds = std::max(0.0, summary.last_solve.guess_time_in_seconds);
    summary.guess_seconds += guess_seconds;
    const int iterations = std::max(0, summary.last_solve.num_iterations);
    summary.num_inner_iterations += iterations;
    summary.inner_iterations_per_outer.push_back(iterations);
    ++summary.num_outer_iterations;
    if (!summary.last_solve.IsConverged()) ++summary.num_unconverged_solves;
    internal::Stopwatch apply;
    const bool usable = summary.last_solve.termination_type != TerminationType::kInvalidInput &&
                        correction_.size() == rhs.size() && correction_.allFinite();
    if (usable) {
      problem.ApplyCorrection(correction_);
    } else {
      ++summary.num_failed_solves;
    }
    summary.solve_seconds += std::max(0.0, elapsed - guess_seconds) + apply.ElapsedSeconds();
    problem.AfterCorrection(j);
  }
  return summary;
}

}  // namespace warmstart
