// The stepper a scene asks for, wired in one place: the XPBD simulator with its projection
// solver, stopping policy and per-outer-iteration warm start, the contact handler only when the
// scene has contacts, the learned guess when a model is given; or the whole step as nonlinear
// least squares over Ceres. rodsim, its studies and bindings build steppers here instead of
// wiring the parts themselves.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "rod/rod_ceres_step.h"
#include "rod/rod_contacts.h"
#include "rod/rod_learned_warm_start.h"
#include "rod/rod_simulator.h"
#include "rod/scene.h"
#include "rod/stepper.h"
#include "warmstart/classical_warm_starts.h"

namespace rod {

/// What a caller adds to a scene's own stepping options.
struct StepperExtras {
  /// A learned guess for the first outer iteration of each step (the later ones keep the
  /// scene's warm start; with the Ceres step, the start "predicted_correction"). Not owned.
  const RodNetwork* network = nullptr;
  /// XPBD with a network only: the best guess in the span of the network's and this classical
  /// guess (Galerkin), e.g. projection.
  std::optional<warmstart::WarmStartType> combine_with;
  /// XPBD with a network only: the outer iterations it serves (kAll: every one, each slot with
  /// its own base history; the model should be trained on every iteration's data,
  /// docs/learned_warm_start.md "Every outer iteration").
  OuterIterationSet served = OuterIterationSet::kFirst;
  /// The learned whole-step start (MakeLearnedStepStart: a model whose rod_encoding.target is
  /// step_correction_to_previous): each step starts from its prediction of the step's final
  /// multipliers instead of the previous step's (RodSimulator::set_step_start_predictor). Needs
  /// an XPBD linear projection solver, solver.multiplier_warm_start "all" and no coupled
  /// contacts. Not owned.
  const RodNetwork* step_network = nullptr;
};

/// Whether `network` can serve `scene`'s stepper: a model whose encoding needs the projection's
/// history (a correction or rhs-scaled target) cannot start the Ceres step, which has no such
/// history; the Ceres step takes a network only as its "predicted_correction" start. False with
/// the reason in *error (naming the encoding and the scene key).
bool CheckLearnedModelFits(const Scene& scene, const RodNetwork& network, std::string* error);

/// A Stepper that owns what its scene needs.
class SceneStepper final : public Stepper {
 public:
  StepSummary Step(RodState* state) override { return stepper_->Step(state); }
  const RodModel& model() const override { return stepper_->model(); }
  std::string SolverName() const override { return stepper_->SolverName(); }
  std::string WarmStartName() const override { return stepper_->WarmStartName(); }
  std::vector<std::string> EffectNames() const override { return stepper_->EffectNames(); }

  /// The XPBD simulator, or nullptr for the Ceres step.
  RodSimulator* xpbd() { return xpbd_; }
  /// The contact handler, or nullptr in a scene without contacts.
  const RodContactHandler* contacts() const { return contacts_.get(); }
  /// The warm start of the XPBD projection (the scene's classical one, or the learned
  /// composite); nullptr for the Ceres step.
  warmstart::OuterIterationWarmStart* warm_start() { return warm_start_.get(); }
  /// The network's slot of the warm start, or nullptr without a network.
  const RodLearnedWarmStart* learned() const;
  /// The learned whole-step start, or nullptr without StepperExtras::step_network.
  const RodLearnedWarmStart* step_start() const { return step_start_.get(); }

 private:
  friend std::unique_ptr<SceneStepper> CreateStepper(const Scene&, const RodModel&,
                                                     const StepperExtras&, std::string*);
  std::unique_ptr<Stepper> stepper_;
  RodSimulator* xpbd_ = nullptr;
  std::unique_ptr<RodContactHandler> contacts_;
  std::unique_ptr<warmstart::OuterIterationWarmStart> warm_start_;
  std::unique_ptr<RodLearnedWarmStart> step_start_;
  bool learned_ = false;
};

/// Builds the stepper of `scene` for `model` (which must outlive it). nullptr with *error naming
/// the scene's key or the problem if the options are invalid or do not go together (Ceres with
/// contacts, a network that does not fit: see CheckLearnedModelFits).
std::unique_ptr<SceneStepper> CreateStepper(const Scene& scene, const RodModel& model,
                                            const StepperExtras& extras, std::string* error);

}  // namespace rod
