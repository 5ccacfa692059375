// Names and range checks of the step options (see step_options.h).
#include "rod/step_options.h"

#include <algorithm>
#include <cmath>

#include "warmstart/enum_names.h"

namespace rod {
const char* OperatorFormToString(OperatorForm form) {
  switch (form) {
    case OperatorForm::kAssembled: return "assembled";
    case OperatorForm::kBlocks: return "blocks";
    case OperatorForm::kMatrixFree: return "matrix_free";
  }
  return "unknown";
}

bool ParseOperatorForm(const std::string& name, OperatorForm* form) {
  return warmstart::ParseEnumName(
      name, {OperatorForm::kAssembled, OperatorForm::kBlocks, OperatorForm::kMatrixFree},
      OperatorFormToString, form);
}

const char* ContactProjectionToString(ContactProjection projection) {
  switch (projection) {
    case ContactProjection::kAlternating: return "alternating";
    case ContactProjection::kCoupled: return "coupled";
  }
  return "unknown";
}

const std::vector<ContactProjection>& AllContactProjections() {
  static const std::vector<ContactProjection> projections = {ContactProjection::kAlternating,
                                                             ContactProjection::kCoupled};
  return projections;
}

const char* MultiplierWarmStartToString(MultiplierWarmStart start) {
  switch (start) {
    case MultiplierWarmStart::kNone: return "none";
    case MultiplierWarmStart::kContacts: return "contacts";
    case MultiplierWarmStart::kAll: return "all";
  }
  return "unknown";
}

const std::vector<MultiplierWarmStart>& AllMultiplierWarmStarts() {
  static const std::vector<MultiplierWarmStart> starts = {
      MultiplierWarmStart::kNone, MultiplierWarmStart::kContacts, MultiplierWarmStart::kAll};
  return starts;
}

const char* ContactSolverToString(ContactSolver solver) {
  switch (solver) {
    case ContactSolver::kActiveSet: return "active_set";
    case ContactSolver::kContactSpace: return "contact_space";
  }
  return "unknown";
}

const std::vector<ContactSolver>& AllContactSolvers() {
  static const std::vector<ContactSolver> solvers = {ContactSolver::kActiveSet,
                                                     ContactSolver::kContactSpace};
  return solvers;
}

const std::vector<std::string>& RodCeresTrustRegionNames() {
  static const std::vector<std::string> names = {"levenberg_marquardt", "dogleg"};
  return names;
}

const std::vector<std::string>& RodCeresLinearSolverNames() {
  static const std::vector<std::string> names = {"dense_qr", "dense_normal_cholesky",
                                                 "sparse_normal_cholesky", "iterative_schur",
                                                 "cgnr"};
  return names;
}

const char* ProjectionSolverTypeToString(ProjectionSolverType type) {
  switch (type) {
    case ProjectionSolverType::kConjugateGradient: return "cg";
    case ProjectionSolverType::kGaussSeidel: return "gauss_seidel";
    case ProjectionSolverType::kCholmod: return "cholmod";
    case ProjectionSolverType::kDirect: return "direct";
    case ProjectionSolverType::kXpbdGaussSeidel: return "xpbd_gauss_seidel";
    case ProjectionSolverType::kCeres: return "ceres";
    case ProjectionSolverType::kGuessOnly: return "guess_only";
    case ProjectionSolverType::kDeflatedConjugateGradient: return "deflated_cg";
    case ProjectionSolverType::kBlockCholesky: return "block_cholesky";
  }
  return "unknown";
}

const std::vector<ProjectionSolverType>& SelectableProjectionSolverTypes() {
  static const std::vector<ProjectionSolverType> types = {
      ProjectionSolverType::kConjugateGradient, ProjectionSolverType::kDeflatedConjugateGradient,
      ProjectionSolverType::kGaussSeidel,       ProjectionSolverType::kCholmod,
      ProjectionSolverType::kBlockCholesky,     ProjectionSolverType::kDirect,
      ProjectionSolverType::kXpbdGaussSeidel,   ProjectionSolverType::kCeres};
  return types;
}

bool ParseProjectionSolverType(const std::string& name, ProjectionSolverType* type) {
  for (ProjectionSolverType candidate : SelectableProjectionSolverTypes()) {
    if (name == ProjectionSolverTypeToString(candidate)) {
      *type = candidate;
      return true;
    }
  }
  return false;
}

const char* RodCeresStartToString(RodCeresStart start) {
  switch (start) {
    case RodCeresStart::kInertialPrediction: return "inertial";
    case RodCeresStart::kPreviousSolution: return "previous";
    case RodCeresStart::kExtrapolation: return "extrapolation";
    case RodCeresStart::kPreviousCorrection: return "previous_correction";
    case RodCeresStart::kPredictedCorrection: return "predicted_correction";
  }
  return "unknown";
}

const std::vector<RodCeresStart>& AllRodCeresStarts() {
  static const std::vector<RodCeresStart> starts = {
      RodCeresStart::kInertialPrediction, RodCeresStart::kPreviousSolution,
      RodCeresStart::kExtrapolation, RodCeresStart::kPreviousCorrection,
      RodCeresStart::kPredictedCorrection};
  return starts;
}

bool ParseRodCeresStart(const std::string& name, RodCeresStart* start) {
  for (RodCeresStart candidate : AllRodCeresStarts()) {
    if (name == RodCeresStartToString(candidate)) {
      *start = candidate;
      return true;
    }
  }
  return false;
}

const std::vector<OperatorForm>& AllOperatorForms() {
  static const std::vector<OperatorForm> forms = {OperatorForm::kBlocks, OperatorForm::kAssembled,
                                                  OperatorForm::kMatrixFree};
  return forms;
}

namespace {

bool IsLinear(const ProjectionSolverOptions& o) {
  return o.type != ProjectionSolverType::kXpbdGaussSeidel &&
         o.type != ProjectionSolverType::kCeres;
}

bool IsDeflated(const ProjectionSolverOptions& o) {
  return o.type == ProjectionSolverType::kDeflatedConjugateGradient;
}

}  // namespace

const warmstart::OptionSchema<ProjectionSolverOptions>& ProjectionSolverSchema() {
  using Options = ProjectionSolverOptions;
  static const warmstart::OptionSchema<Options> schema = [] {
    warmstart::OptionSchema<Options> s;
    s.Choice<ProjectionSolverType>(
        "type", SelectableProjectionSolverTypes(), ProjectionSolverTypeToString,
        [](Options& o) -> ProjectionSolverType& { return o.type; },
        "how each step projects its constraints (docs/rod_simulator.md)",
        {ProjectionSolverType::kGuessOnly});
    s.Choice<warmstart::PreconditionerType>(
         "preconditioner", warmstart::AllPreconditionerTypes(),
         warmstart::PreconditionerTypeToString,
         [](Options& o) -> warmstart::PreconditionerType& { return o.preconditioner; },
         "of the conjugate gradient")
        .When([](const Options& o) {
                return o.type == ProjectionSolverType::kConjugateGradient || IsDeflated(o);
              },
              "type cg or deflated_cg");
    s.Include(warmstart::RecycledSpaceSchema(),
              [](Options& o) -> warmstart::DeflatedConjugateGradientOptions& { return o.deflated; },
              IsDeflated);
    s.Choice<OperatorForm>("operator", AllOperatorForms(), OperatorFormToString,
                           [](Options& o) -> OperatorForm& { return o.operator_form; },
                           "how S applies itself: 6x6 blocks, CSR, or matrix-free")
        .When(IsLinear, "a linear projection solver");
    s.Choice<ContactProjection>(
         "contact_projection", AllContactProjections(), ContactProjectionToString,
         [](Options& o) -> ContactProjection& { return o.contact_projection; },
         "ground contacts as a separate pass after each outer iteration, or as rows of S")
        .When(IsLinear, "a linear projection solver");
    s.Choice<MultiplierWarmStart>(
         "multiplier_warm_start", AllMultiplierWarmStarts(), MultiplierWarmStartToString,
         [](Options& o) -> MultiplierWarmStart& { return o.multiplier_warm_start; },
         "where each step's multipliers start: zero, or the previous step's of the same contact "
         "(and joint)")
        .When(IsLinear, "a linear projection solver");
    s.Choice<ContactSolver>(
         "contact_solver", AllContactSolvers(), ContactSolverToString,
         [](Options& o) -> ContactSolver& { return o.contact_solver; },
         "coupled contacts: an active-set loop re-factorising S, or projected Gauss-Seidel on "
         "the contact rows' Schur complement (type direct)")
        .When(IsLinear, "a linear projection solver");
    s.Include(warmstart::InnerStoppingSchema(),
              [](Options& o) -> warmstart::InnerStoppingOptions& { return o.inner; }, IsLinear);
    s.Include(warmstart::OuterLoopSchema(),
              [](Options& o) -> warmstart::OuterLoopOptions& { return o.outer; },
              [](const Options& o) { return o.type != ProjectionSolverType::kCeres; });
    s.Choice<RodCeresStart>("start", AllRodCeresStarts(), RodCeresStartToString,
                            [](Options& o) -> RodCeresStart& { return o.ceres.start; },
                            "where each Ceres solve starts")
        .When([](const Options& o) { return o.type == ProjectionSolverType::kCeres; },
              "type ceres");
    return s;
  }();
  return schema;
}

const warmstart::OptionSchema<RodCeresSolverOptions>& RodCeresSolverSchema() {
  using warmstart::NumberRange;
  using Options = RodCeresSolverOptions;
  static const warmstart::OptionSchema<Options> schema = [] {
    warmstart::OptionSchema<Options> s;
    s.Name("trust_region", RodCeresTrustRegionNames(),
           [](Options& o) -> std::string& { return o.trust_region; });
    s.Name("linear_solver", RodCeresLinearSolverNames(),
           [](Options& o) -> std::string& { return o.linear_solver; });
    s.Integer("max_iterations", 1, 1'000'000, [](Options& o) -> int& { return o.max_iterations; },
              "Levenberg-Marquardt (or dogleg) iterations per step");
    s.Number("function_tolerance", NumberRange::Open(0, 1), "",
             [](Options& o) -> double& { return o.function_tolerance; });
    return s;
  }();
  return schema;
}

bool ProjectionSolverOptions::IsValid(std::string* error) const {
  if (!ProjectionSolverSchema().Validate(*this, "solver.", error)) return false;
  return type != ProjectionSolverType::kCeres ||
         RodCeresSolverSchema().Validate(ceres, "solver.ceres.", error);
}

const warmstart::OptionSchema<SimulatorOptions>& SimulatorStepSchema() {
  using warmstart::NumberRange;
  static const warmstart::OptionSchema<SimulatorOptions> schema = [] {
    warmstart::OptionSchema<SimulatorOptions> s;
    s.Number("time_step", NumberRange::Positive(), "s",
             [](SimulatorOptions& o) -> double& { return o.time_step_in_seconds; },
             "h of every step");
    s.Integer("substeps", 1, kMaxNumSubsteps,
              [](SimulatorOptions& o) -> int& { return o.num_substeps; },
              "each step runs as this many substeps of h / substeps");
    s.Integer("max_substeps", 0, kMaxNumSubsteps,
              [](SimulatorOptions& o) -> int& { return o.max_substeps; },
              "a step that does not converge runs again with 2, 4, ... times the substeps, up to "
              "this many (0: never)");
    return s;
  }();
  return schema;
}

bool SimulatorOptions::IsValid(std::string* error) const {
  if (!SimulatorStepSchema().Validate(*this, "", error) || !solver.IsValid(error) ||
      !warmstart::ClassicalWarmStartSchema().Validate(warm_start, "warm_start.", error)) {
    return false;
  }
  if (max_substeps == 0) return true;
  auto fail = [&](const std::string& why) {
    if (error != nullptr) *error = "max_substeps: value " + std::to_string(max_substeps) + ": " + why;
    return false;
  };
  if (max_substeps <= num_substeps) {
    return fail("must be 0 (never split a step) or above substeps (" +
                std::to_string(num_substeps) + ")");
  }
  if (solver.outer.violation_tolerance <= 0) {
    return fail("needs solver.constraint_tolerance > 0 (with a fixed count of outer iterations "
                "no step is unconverged, so none would be split)");
  }
  return true;
}

}  // namespace rod
