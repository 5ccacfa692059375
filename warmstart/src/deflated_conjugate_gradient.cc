// Deflated PCG with a recycled space: options, the safeguarded solve, the harvest (see the header).
#include "warmstart/deflated_conjugate_gradient.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "internal/conjugate_gradient_kernel.h"
#include "internal/recycled_space.h"
#include "internal/solve_checks.h"

namespace warmstart {
namespace {

// The refresh rule compares convergence rates; a solve of fewer iterations, or one that reduced
// its residual by less than a decade, says too little about the rate to judge the space by.
constexpr int kMinIterationsForRate = 5;
constexpr double kMinReductionForRate = 10.0;

internal::RecycledSpaceSettings SettingsOf(const DeflatedConjugateGradientOptions& options) {
  internal::RecycledSpaceSettings settings;
  settings.max_dimension = options.recycled_dimension;
  settings.num_harvested_directions = options.harvest_num_directions;
  settings.max_condition_number = options.max_condition_number;
  settings.max_rate_ratio = options.max_rate_ratio;
  return settings;
}

// Iterations per decade of residual reduction, or -1 when the solve says too little.
double IterationsPerDecade(int iterations, double start_norm, double final_norm) {
  if (iterations < kMinIterationsForRate || !(final_norm > 0.0) ||
      !(start_norm >= kMinReductionForRate * final_norm)) {
    return -1;
  }
  return iterations / std::log10(start_norm / final_norm);
}

}  // namespace

const OptionSchema<DeflatedConjugateGradientOptions>& RecycledSpaceSchema() {
  using Options = DeflatedConjugateGradientOptions;
  static const OptionSchema<Options> schema = [] {
    OptionSchema<Options> s;
    s.Integer("recycled_dimension", 1, 256, [](Options& o) -> int& { return o.recycled_dimension; },
              "k, the approximate low eigenvectors kept across solves");
    s.Integer("harvest_num_directions", 1, 512,
              [](Options& o) -> int& { return o.harvest_num_directions; },
              "the first search directions of each solve that refresh the space");
    s.Number("max_condition_number", NumberRange{1.0, std::numeric_limits<double>::infinity(), true,
                                                 false},
             "", [](Options& o) -> double& { return o.max_condition_number; },
             "of W'AW; directions beyond it are dropped as dependent");
    s.Number("max_rate_ratio", NumberRange::Positive(), "",
             [](Options& o) -> double& { return o.max_rate_ratio; },
             "drop the space when a deflated solve converges slower per decade than this times "
             "the plain iteration");
    return s;
  }();
  return schema;
}

const OptionSchema<DeflatedConjugateGradientOptions>& DeflatedConjugateGradientSchema() {
  using Options = DeflatedConjugateGradientOptions;
  static const OptionSchema<Options> schema = [] {
    OptionSchema<Options> s;
    s.Choice<PreconditionerType>("preconditioner", AllPreconditionerTypes(),
                                 PreconditionerTypeToString,
                                 [](Options& o) -> PreconditionerType& { return o.preconditioner; },
                                 "M in the deflated PCG iteration");
    s.Integer("block_size", 1, 1000, [](Options& o) -> int& { return o.block_size; },
              "rows per block of the block-Jacobi preconditioner")
        .When([](const Options& o) { return o.preconditioner == PreconditionerType::kBlockJacobi; },
              "preconditioner block_jacobi");
    s.Include(RecycledSpaceSchema(), [](Options& o) -> Options& { return o; });
    s.Boolean("record_residual_history",
              [](Options& o) -> bool& { return o.record_residual_history; },
              "keep ||r|| per iteration in the summary");
    return s;
  }();
  return schema;
}

bool DeflatedConjugateGradientOptions::IsValid(std::string* error) const {
  return DeflatedConjugateGradientSchema().Validate(*this, "", error);
}

DeflatedConjugateGradientSolver::DeflatedConjugateGradientSolver(
    const DeflatedConjugateGradientOptions& options)
    : options_(options),
      preconditioner_(CreatePreconditioner(options.preconditioner, options.block_size)),
      work_(std::make_unique<internal::ConjugateGradientWorkspace>()),
      space_(std::make_unique<internal::RecycledSpace>()) {
  space_->set_settings(SettingsOf(options));
}

DeflatedConjugateGradientSolver::~DeflatedConjugateGradientSolver() = default;

std::string DeflatedConjugateGradientSolver::Name() const {
  std::string name = "deflated_conjugate_gradient(";
  name += PreconditionerTypeToString(options_.preconditioner);
  if (options_.preconditioner == PreconditionerType::kBlockJacobi) {
    name += "," + std::to_string(options_.block_size);
  }
  return name + "," + std::to_string(options_.recycled_dimension) + ")";
}

SolverRequirements DeflatedConjugateGradientSolver::requirements() const {
  SolverRequirements requirements;
  requirements.needs_matrix_entries =
      options_.preconditioner == PreconditionerType::kIncompleteCholesky;
  return requirements;
}

int DeflatedConjugateGradientSolver::recycled_dimension() const { return space_->dimension(); }

const Matrix& DeflatedConjugateGradientSolver::recycled_space() const {
  return space_->directions();
}

void DeflatedConjugateGradientSolver::SetRecycledSpace(const Matrix& directions) {
  space_->SetDirections(directions);
}

void DeflatedConjugateGradientSolver::ResetRecycledSpace() { space_->Clear(); }

void DeflatedConjugateGradientSolver::DoSolve(const LinearOperator& op, const Vector& rhs,
                                              const StoppingCriteria& criteria, const Bounds*,
                                              Vector* x, SolveSummary* summary) {
  std::string error;
  if (!options_.IsValid(&error)) {
    return summary->SetTermination(TerminationType::kInvalidInput, "invalid options: " + error, -1);
  }
  if (!preconditioner_->Compute(op, &error)) {
    return summary->SetTermination(TerminationType::kInvalidInput, error, -1);
  }
  double space_seconds = 0.0;
  std::string note;
  int used = 0;
  {
    internal::Stopwatch stopwatch;
    used = space_->Prepare(op, &note);
    space_seconds += stopwatch.ElapsedSeconds();
  }
  double start_norm =
      internal::RunConjugateGradient(op, rhs, criteria, *preconditioner_,
                                     options_.record_residual_history, space_.get(), work_.get(),
                                     x, summary);
  if (used > 0 && summary->termination_type == TerminationType::kNumericalFailure) {
    // Deflation must never be why a solve fails: drop the space and solve again from the guess
    // with the plain iteration, which then reports the operator's own breakdown, if any.
    const int deflated_iterations = std::max(summary->num_iterations, 0);
    const std::string reason = summary->message;
    *x = work_->x_start;
    space_->SetDirections(Matrix());
    note += note.empty() ? "" : "; ";
    note += "recycled space dropped: the deflated iteration broke down (" + reason +
            "), solved again without it";
    internal::Stopwatch stopwatch;
    used = space_->Prepare(op, &error);
    space_seconds += stopwatch.ElapsedSeconds();
    start_norm = internal::RunConjugateGradient(op, rhs, criteria, *preconditioner_,
                                                options_.record_residual_history, space_.get(),
                                                work_.get(), x, summary);
    summary->num_iterations += deflated_iterations;
  }
  if (summary->IsSolutionUsable()) {
    internal::Stopwatch stopwatch;
    space_->Harvest(*preconditioner_, used,
                    IterationsPerDecade(summary->num_iterations, start_norm,
                                        summary->final_residual_norm),
                    &note);
    space_seconds += stopwatch.ElapsedSeconds();
  }
  summary->recycled_dimension = used;
  summary->deflated_initial_residual_norm = start_norm;
  summary->recycled_space_note = note;
  summary->recycled_space_seconds = space_seconds;
}

std::unique_ptr<DeflatedConjugateGradientSolver> CreateDeflatedConjugateGradientSolver(
    const DeflatedConjugateGradientOptions& options, std::string* error) {
  if (!options.IsValid(error)) return nullptr;
  return std::make_unique<DeflatedConjugateGradientSolver>(options);
}

}  // namespace warmstart
