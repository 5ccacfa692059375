// The generic outer loop (see outer_loop.h).
#include "warmstart/outer_loop.h"

#include <algorithm>
#include <cmath>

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
             "stop the outer iterations once the violation is below it, and report the step as "
             "unconverged if outer_iterations runs out first; 0: run them all (a fixed count)");
    s.Boolean("line_search", [](Options& o) -> bool& { return o.line_search; },
              "halve a correction until the residual decreases enough");
    s.Integer("line_search_halvings", 1, 30,
              [](Options& o) -> int& { return o.max_num_halvings; },
              "halvings of one correction, at most")
        .When([](const Options& o) { return o.line_search; });
    s.Integer("line_search_memory", 1, 100,
              [](Options& o) -> int& { return o.line_search_memory; },
              "iterates whose largest merit a trial must decrease (1: monotone)")
        .When([](const Options& o) { return o.line_search; });
    return s;
  }();
  return schema;
}

bool OuterLoopOptions::IsValid(std::string* error) const {
  if (!OuterLoopSchema().Validate(*this, "", error)) return false;
  if (max_consecutive_failed_line_searches < 0 || max_consecutive_failed_line_searches > 1000) {
    if (error != nullptr) {
      *error = "max_consecutive_failed_line_searches: value " +
               std::to_string(max_consecutive_failed_line_searches) +
               " is out of range ([0, 1000], an integer)";
    }
    return false;
  }
  return true;
}

void OuterLoop::ApplyWithLineSearch(LinearizedProblem& problem, int outer_iteration, double eta,
                                    const OuterLoopOptions& options, OuterLoopSummary* summary) {
  // Eisenstat and Walker's sufficient-decrease constant.
  constexpr double kSufficientDecrease = 1e-4;
  const size_t memory = static_cast<size_t>(options.line_search_memory);
  const size_t first = recent_merits_.size() > memory ? recent_merits_.size() - memory : 0;
  const double merit =
      *std::max_element(recent_merits_.begin() + static_cast<std::ptrdiff_t>(first),
                        recent_merits_.end());
  const double decrease = kSufficientDecrease * (1.0 - std::min(std::max(eta, 0.0), 1.0));
  problem.SaveIterate();
  double step = 1.0, best_step = 1.0, best_merit = std::numeric_limits<double>::infinity();
  for (int halving = 0;; ++halving) {
    if (halving > 0) problem.RestoreIterate();
    if (step == 1.0) {
      problem.ApplyCorrection(correction_);
    } else {
      scaled_ = step * correction_;
      problem.ApplyCorrection(scaled_);
    }
    problem.Evaluate(outer_iteration + 1);
    const double trial = problem.Merit();
    if (std::isfinite(trial) && trial <= (1.0 - decrease * step) * merit) return;
    if (std::isfinite(trial) && trial < best_merit) best_merit = trial, best_step = step;
    if (halving == options.max_num_halvings) break;
    step *= 0.5;
    ++summary->num_line_search_halvings;
  }
  // No trial passed: keep the best one (the last trial is the current iterate otherwise); if no
  // trial was even finite, keep the iterate as it was before the correction.
  ++summary->num_failed_line_searches;
  if (!std::isfinite(best_merit)) {
    problem.RestoreIterate();
    problem.Evaluate(outer_iteration + 1);
  } else if (best_step != step) {
    problem.RestoreIterate();
    scaled_ = best_step * correction_;
    problem.ApplyCorrection(scaled_);
    problem.Evaluate(outer_iteration + 1);
  }
}

OuterLoopSummary OuterLoop::Run(LinearizedProblem& problem, LinearSolver& solver,
                                WarmStart& warm_start, InnerStopping& stopping,
                                const OuterLoopOptions& options) {
  OuterLoopSummary summary;
  stopping.Begin();
  const double tolerance = options.violation_tolerance;
  const bool check_violation = tolerance > 0;
  // A fixed count (no tolerance) is the plain iteration: nothing to damp towards.
  const bool line_search = options.line_search && check_violation && problem.SupportsLineSearch();
  const double inner_cap =
      check_violation ? problem.InnerToleranceCap(tolerance) : std::numeric_limits<double>::infinity();
  internal::Stopwatch evaluate;
  problem.Evaluate(0);
  summary.linearize_seconds += evaluate.ElapsedSeconds();
  summary.violations.push_back(problem.Violation());
  recent_merits_.clear();
  if (line_search) recent_merits_.push_back(problem.Merit());
  // The iterate of smallest merit, where an unconverged solve ends (SupportsBestIterate).
  const bool keep_best = check_violation && problem.SupportsBestIterate();
  int best = 0;
  double best_merit = keep_best ? problem.Merit() : 0.0;
  if (keep_best) problem.SaveBestIterate();
  int failed_in_a_row = 0;  // consecutive line searches that found no decrease
  for (int j = 0;; ++j) {
    if (check_violation && summary.violations.back() < tolerance) {
      summary.reached_violation_tolerance = true;
      break;
    }
    // A non-finite residual cannot be iterated away: stop and let the caller report it.
    if (!std::isfinite(summary.violations.back())) break;
    if (j == options.max_num_outer_iterations) break;
    if (options.max_consecutive_failed_line_searches > 0 &&
        failed_in_a_row >= options.max_consecutive_failed_line_searches) {
      summary.stalled = true;
      break;
    }
    internal::Stopwatch linearize;
    problem.Linearize(j);
    summary.linearize_seconds += linearize.ElapsedSeconds();
    const Vector& rhs = problem.rhs();
    const double rhs_norm = rhs.norm();
    summary.rhs_norms.push_back(rhs_norm);
    StoppingCriteria criteria = stopping.Next(j, rhs_norm);
    criteria.absolute_tolerance = std::min(criteria.absolute_tolerance, inner_cap);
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
    bool usable = summary.last_solve.termination_type != TerminationType::kInvalidInput &&
                  correction_.size() == rhs.size() && correction_.allFinite();
    if (usable) {
      problem.PrepareCorrection(&correction_);
      usable = correction_.allFinite();
    }
    bool evaluated = false;
    if (!usable) {
      ++summary.num_failed_solves;
    } else if (line_search) {
      const double eta = rhs_norm > 0 ? summary.last_solve.final_residual_norm / rhs_norm : 0.0;
      const int failed_before = summary.num_failed_line_searches;
      ApplyWithLineSearch(problem, j, eta, options, &summary);
      failed_in_a_row =
          summary.num_failed_line_searches > failed_before ? failed_in_a_row + 1 : 0;
      evaluated = true;
    } else {
      problem.ApplyCorrection(correction_);
    }
    summary.solve_seconds += std::max(0.0, elapsed - guess_seconds) + apply.ElapsedSeconds();
    if (problem.AfterCorrection(j) || !evaluated) {
      internal::Stopwatch again;
      problem.Evaluate(j + 1);
      summary.linearize_seconds += again.ElapsedSeconds();
    }
    summary.violations.push_back(problem.Violation());
    if (line_search) recent_merits_.push_back(problem.Merit());
    // A NaN merit is never below the best (which starts finite or not at all).
    if (keep_best && problem.Merit() < best_merit) {
      best = static_cast<int>(summary.violations.size()) - 1;
      best_merit = problem.Merit();
      problem.SaveBestIterate();
    }
  }
  summary.initial_violation = summary.violations.front();
  summary.final_iterate = static_cast<int>(summary.violations.size()) - 1;
  if (keep_best && !summary.reached_violation_tolerance && best != summary.final_iterate) {
    internal::Stopwatch restore;
    problem.RestoreBestIterate();
    problem.Evaluate(best);
    summary.linearize_seconds += restore.ElapsedSeconds();
    summary.final_iterate = best;
    summary.final_violation = problem.Violation();
  } else {
    summary.final_violation = summary.violations.back();
  }
  return summary;
}

}  // namespace warmstart
