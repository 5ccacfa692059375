// Names and range checks of the step options (see step_options.h).
#include "rod/step_options.h"

#include <algorithm>
#include <cmath>

#include "warmstart/enum_names.h"

namespace rod {
namespace {

bool Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

}  // namespace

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
  }
  return "unknown";
}

const std::vector<ProjectionSolverType>& SelectableProjectionSolverTypes() {
  static const std::vector<ProjectionSolverType> types = {
      ProjectionSolverType::kConjugateGradient, ProjectionSolverType::kGaussSeidel,
      ProjectionSolverType::kCholmod,           ProjectionSolverType::kDirect,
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

bool ProjectionSolverOptions::IsValid(std::string* error) const {
  std::string message;
  if (!outer.IsValid(&message)) return Fail(error, "solver: " + message);
  if (type == ProjectionSolverType::kCeres) {
    // A Ceres choice by name: one of `names`, or an error listing them.
    auto check_name = [&](const char* key, const std::string& name,
                          const std::vector<std::string>& names) {
      if (std::find(names.begin(), names.end(), name) != names.end()) return true;
      std::string allowed;
      for (const std::string& known : names) allowed += (allowed.empty() ? "" : ", ") + known;
      return Fail(error, std::string("solver.ceres.") + key + ": value \"" + name +
                             "\" is not allowed (allowed: " + allowed + ")");
    };
    if (!check_name("trust_region", ceres.trust_region, RodCeresTrustRegionNames()) ||
        !check_name("linear_solver", ceres.linear_solver, RodCeresLinearSolverNames())) {
      return false;
    }
    if (ceres.max_iterations < 1) {
      return Fail(error, "solver.ceres.max_iterations: value " +
                             std::to_string(ceres.max_iterations) + " is out of range (>= 1)");
    }
    if (!(ceres.function_tolerance > 0 && ceres.function_tolerance < 1)) {
      return Fail(error, "solver.ceres.function_tolerance: value " +
                             std::to_string(ceres.function_tolerance) +
                             " is out of range ((0, 1))");
    }
    return true;
  }
  if (!inner.IsValid(&message)) return Fail(error, "solver: " + message);
  return true;
}

bool SimulatorOptions::IsValid(std::string* error) const {
  if (!(time_step_in_seconds > 0) || !std::isfinite(time_step_in_seconds)) {
    return Fail(error, "time_step: value " + std::to_string(time_step_in_seconds) +
                           " is out of range (> 0 s)");
  }
  if (!solver.IsValid(error)) return false;
  std::string message;
  if (!warm_start.IsValid(&message)) return Fail(error, "warm_start: " + message);
  return true;
}

}  // namespace rod
