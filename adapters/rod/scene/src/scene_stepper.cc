// The stepper factory: a scene's options (and a caller's extras) to a wired stepper (see
// scene_stepper.h).
#include "rod/scene_stepper.h"

#include "warmstart/nonlinear_least_squares.h"

namespace rod {
namespace {

bool Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

}  // namespace

bool CheckLearnedModelFits(const Scene& scene, const RodNetwork& network, std::string* error) {
  const ProjectionSolverOptions& solver = scene.simulator.solver;
  if (solver.type != ProjectionSolverType::kCeres) return true;
  if (solver.ceres.start != RodCeresStart::kPredictedCorrection) {
    return Fail(error, "with solver type ceres the network's dp is the start "
                       "\"predicted_correction\" only (scene key solver.start)");
  }
  if (network.encoding.target != RodTarget::kMultipliers) {
    // The Ceres step has no first-iteration solutions or b to give such a model.
    return Fail(error, "the rod encoding " + network.encoding.ToJson().dump() +
                           " needs the projection solve's history; the Ceres start needs target "
                           "\"multipliers\" (e.g. models/bending_mse.json)");
  }
  return true;
}

const RodLearnedWarmStart* SceneStepper::learned() const {
  if (!learned_ || warm_start_ == nullptr) return nullptr;
  return &static_cast<const RodLearnedWarmStart&>(warm_start_->slot(0));
}

std::unique_ptr<SceneStepper> CreateStepper(const Scene& scene, const RodModel& model,
                                            const StepperExtras& extras, std::string* error) {
  std::unique_ptr<SceneStepper> stepper(new SceneStepper);
  const SimulatorOptions& options = scene.simulator;
  const ProjectionSolverOptions& solver = options.solver;
  if (extras.combine_with.has_value() &&
      (extras.network == nullptr || solver.type == ProjectionSolverType::kCeres)) {
    Fail(error, "combining guesses (combine_with) needs a network and an XPBD projection solver");
    return nullptr;
  }
  if (extras.network != nullptr && !CheckLearnedModelFits(scene, *extras.network, error)) {
    return nullptr;
  }
  if (extras.step_network != nullptr) {
    if (solver.type == ProjectionSolverType::kCeres ||
        solver.type == ProjectionSolverType::kXpbdGaussSeidel) {
      Fail(error, std::string("the learned step start needs an XPBD projection solver that "
                              "forms the system (solver.type is ") +
                      ProjectionSolverTypeToString(solver.type) + ")");
      return nullptr;
    }
    if (solver.multiplier_warm_start != MultiplierWarmStart::kAll) {
      Fail(error, std::string("solver.multiplier_warm_start: value \"") +
                      MultiplierWarmStartToString(solver.multiplier_warm_start) +
                      "\" does not start from the joints' multipliers; the learned step start "
                      "needs \"all\"");
      return nullptr;
    }
    if (solver.contact_projection == ContactProjection::kCoupled) {
      Fail(error, "solver.contact_projection: value \"coupled\" is not allowed with the learned "
                  "step start, which predicts the joints' multipliers alone (allowed: "
                  "alternating)");
      return nullptr;
    }
    stepper->step_start_ = MakeLearnedStepStart(*extras.step_network, error);
    if (stepper->step_start_ == nullptr) return nullptr;
  }

  if (solver.type == ProjectionSolverType::kCeres) {
    if (scene.HasContacts()) {
      Fail(error, "solver.type = ceres does not support contacts (ground, rod_contacts)");
      return nullptr;
    }
    if (options.num_substeps != 1) {
      Fail(error, "substeps: value " + std::to_string(options.num_substeps) +
                      " is not allowed with solver.type = ceres (allowed: 1; the Ceres step is "
                      "implicit: lower time_step instead)");
      return nullptr;
    }
    if (options.max_substeps != 0) {
      Fail(error, "max_substeps: value " + std::to_string(options.max_substeps) +
                      " is not allowed with solver.type = ceres (allowed: 0; the Ceres step is "
                      "implicit and is not split)");
      return nullptr;
    }
    RodCeresStepperOptions ceres;
    ceres.time_step_in_seconds = options.time_step_in_seconds;
    ceres.start = solver.ceres.start;
    // The scene reader accepts only names these parsers know (checked by a rod_ceres test).
    if (!warmstart::ParseTrustRegionStrategy(solver.ceres.trust_region,
                                             &ceres.solver.trust_region) ||
        !warmstart::ParseNonlinearLinearSolver(solver.ceres.linear_solver,
                                               &ceres.solver.linear_solver)) {
      Fail(error, "solver.ceres: unknown trust region or linear solver");
      return nullptr;
    }
    ceres.solver.max_num_iterations = solver.ceres.max_iterations;
    ceres.solver.function_tolerance = solver.ceres.function_tolerance;
    std::unique_ptr<RodCeresStepper> ceres_stepper = RodCeresStepper::Create(model, ceres, error);
    if (ceres_stepper == nullptr) return nullptr;
    if (extras.network != nullptr) {
      auto predictor = std::make_shared<RodCorrectionNetwork>(*extras.network);
      ceres_stepper->set_correction_predictor(
          [predictor](const RodModel& m, const RodState& predicted, std::vector<Vector6>* dp) {
            return predictor->Predict(m, predicted, dp);
          });
    }
    stepper->stepper_ = std::move(ceres_stepper);
    return stepper;
  }

  std::unique_ptr<RodSimulator> simulator = RodSimulator::Create(model, options, error);
  if (simulator == nullptr) return nullptr;
  if (solver.contact_projection == ContactProjection::kCoupled && !scene.HasContacts()) {
    Fail(error, "solver.contact_projection: value \"coupled\" needs contacts (a \"ground\" or "
                "\"rod_contacts\"; allowed without them: alternating)");
    return nullptr;
  }
  // Contacts run only when the scene asks for them: no handler, no collision work.
  if (scene.HasContacts()) {
    stepper->contacts_ = RodContactHandler::Create(scene.ground, scene.rod_contacts, error);
    if (stepper->contacts_ == nullptr) return nullptr;
    simulator->set_contact_handler(stepper->contacts_.get());
  }
  const int num_outer = solver.outer.max_num_outer_iterations;
  if (extras.network != nullptr) {
    std::optional<warmstart::ClassicalWarmStartOptions> combine;
    if (extras.combine_with.has_value()) {
      combine = options.warm_start;
      combine->type = *extras.combine_with;
    }
    // The network serves the first outer iteration (or every one, extras.served); the scene's
    // guess serves the others.
    stepper->warm_start_ =
        MakeLearnedWarmStart(*extras.network, options.warm_start.safeguard, options.warm_start,
                             num_outer, combine ? &*combine : nullptr, error, extras.served);
    stepper->learned_ = true;
  } else {
    stepper->warm_start_ =
        warmstart::CreateOuterIterationWarmStart(options.warm_start, num_outer, error);
  }
  if (stepper->warm_start_ == nullptr) return nullptr;
  simulator->set_warm_start(stepper->warm_start_.get());
  simulator->set_step_start_predictor(stepper->step_start_.get());
  stepper->xpbd_ = simulator.get();
  stepper->stepper_ = std::move(simulator);
  return stepper;
}

}  // namespace rod
