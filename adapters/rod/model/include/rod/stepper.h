// The interface of a rod time stepper, whatever its method (XPBD with any projection strategy,
// or the whole step as nonlinear least squares over Ceres), and the summary every step returns.
//
// Design note. A step is a short pipeline of named stages, each timed in StageSeconds:
//   predict         symplectic Euler for the free segments (gravity, forces);
//   detect          contact candidates from (p, p*), only in scenes with contacts;
//   project         the constraint projection: assemble (linearise and build S), guess (the
//                   warm start), solve (the linear solve and the correction), contact_projection
//                   (the separate contact pass of the alternating scheme);
//   velocity        v = (x - x_old) / h, w = 2 Im(q conj(q_old)) / h, damping;
//   post_stabilize  corrections after the velocity update (ground restitution), contacts only;
//   measure         one pass over the constraints for the step's violation figures.
// A stage a scene does not ask for costs nothing: there is no contact object without contacts.
#pragma once

#include <string>
#include <vector>

#include "rod/rod_model.h"
#include "rod/rod_state.h"

namespace rod {

struct StageSeconds {
  double predict = 0, detect = 0, assemble = 0, guess = 0, solve = 0, contact_projection = 0,
         velocity = 0, post_stabilize = 0, measure = 0;
  /// Everything the contacts cost: detect + contact_projection + post_stabilize.
  double contacts() const { return detect + contact_projection + post_stabilize; }
  double Total() const;
  void Add(const StageSeconds& other);
};

struct StepSummary {
  int num_outer_iterations = 0;
  int num_inner_iterations = 0;  ///< Summed over outer iterations.
  std::vector<int> inner_iterations_per_outer;
  std::vector<double> rhs_norms;  ///< ||b_j|| per outer iteration.
  int num_failed_solves = 0;      ///< Solves whose result was not usable (nothing applied).
  int num_unconverged_solves = 0;
  /// Per-joint local solves of the nonlinear Gauss-Seidel strategy that failed (a 6x6 block not
  /// positive definite or a non-finite correction): that joint was skipped in that sweep.
  int num_failed_local_solves = 0;
  /// The scaled nonlinear residual max_rows |w (C + alpha_tilde lambda)| (ConstraintRowScales:
  /// dimensionless, the units of solver.constraint_tolerance) at each iterate of the projection:
  /// violations[0] at the prediction, then one per correction; with substeps the substeps'
  /// entries one after the other. `violation`: the step's final one, with substeps the largest
  /// final one over its substeps (converged: every substep converged).
  std::vector<double> violations;
  double violation = 0;
  /// The step ended below solver.constraint_tolerance. Without a tolerance (a fixed count of
  /// outer iterations) no step claims convergence and none is counted as unconverged.
  bool converged = false;
  bool has_tolerance = false;
  /// Halvings of corrections by the line search, and corrections none of whose trials decreased
  /// the residual enough (the best was kept).
  int num_line_search_halvings = 0;
  int num_failed_line_searches = 0;
  /// Coupled contacts: corrections scaled down before the line search because they would have
  /// moved a segment end by more than half its segment's length (the trust region of
  /// LinearizedProjection::LimitCorrection).
  int num_limited_corrections = 0;
  /// Unconverged projections (substeps) that ended at their iterate of smallest merit (the
  /// line search's residual norm) instead of their last one (warmstart::OuterLoopSummary::final_iterate); `violation` is that
  /// iterate's, `violations` still lists every iterate.
  int num_best_iterate_endings = 0;
  /// solver.multiplier_warm_start: projections (substeps) that started from the previous step's
  /// multipliers, and those whose warm start was undone (its merit was above the cold start's).
  int num_multiplier_warm_starts = 0;
  int num_rejected_multiplier_warm_starts = 0;
  /// Projections with a recalled start that did not converge and ran again from the other start
  /// (cold after warm, warm after an undone warm start), keeping the run that ended lower; the
  /// counts, iterates (the abandoned run's first) and times above include both runs.
  int num_multiplier_warm_start_retries = 0;
  /// Projections (substeps) that converged on their rows but ended with a contact that was not
  /// among their candidates overlapping by more than the tolerance
  /// (ContactHandler::MissedContactViolation): reported unconverged, `violation` that depth.
  int num_missed_contact_endings = 0;
  /// solver.contact_solver "contact_space": the projected solves in contact space (one per outer
  /// iteration with contact rows), their projected Gauss-Seidel sweeps, the solves that reached
  /// their sweep cap above their tolerance, and the seconds spent forming the Schur complement W
  /// and sweeping (both inside seconds.solve).
  int num_contact_space_solves = 0;
  int num_contact_space_sweeps = 0;
  int num_unconverged_contact_space_solves = 0;
  double contact_space_forming_seconds = 0;
  double contact_space_sweep_seconds = 0;
  /// The substeps the step ran with: SimulatorOptions::num_substeps, or more when the step was
  /// split (SimulatorOptions::max_substeps) because it did not converge with fewer.
  int num_substeps = 1;
  /// Split steps: the attempts with fewer substeps that did not converge and were run again from
  /// the step's start. The counts and stage times above include them; the iterate lists
  /// (violations, rhs_norms, inner_iterations_per_outer), `violation` and `converged` are the kept
  /// (last) attempt's.
  int num_abandoned_attempts = 0;
  /// Projections (substeps) stopped before their cap because their line search found no decrease
  /// several times in a row (warmstart::OuterLoopOptions::max_consecutive_failed_line_searches):
  /// only in attempts of a split step that can still split, which RodSimulator::Step then runs
  /// again with more substeps instead of spending the rest of the cap on a stalled iteration.
  int num_stalled_projections = 0;
  /// max over rows of |C + alpha_tilde lambda| at the end of the step (stretch rows m,
  /// bend-twist rows 1/m); the nonlinear XPBD residual.
  double max_constraint_violation = 0;
  double max_stretch_violation = 0;  ///< m, max |C_stretch| at the end of the step.
  bool finite = true;
  StageSeconds seconds;
};

/// Folds the summary of a later substep into `step`, which holds the earlier substeps' (a copy of
/// the first substep's summary to begin with): counts and stage times add,
/// per-solve and per-iterate lists append, the step converged if every substep did, its
/// violation is the worst substep's. The measured figures (max_constraint_violation,
/// max_stretch_violation, finite) are left to the caller's measure stage.
void AddSubstep(const StepSummary& substep, StepSummary* step);

/// Folds an abandoned attempt of a split step into `spent`: its counts and stage times add (as
/// AddSubstep), its iterate lists, violation and convergence are left out (they describe a run
/// the step did not keep: spent->violation and spent->converged stay as they are), and
/// num_abandoned_attempts grows by one.
void AddAbandonedAttempt(const StepSummary& abandoned, StepSummary* spent);

class Stepper {
 public:
  virtual ~Stepper() = default;
  /// Advances `state` by one time step. Never throws; numerical trouble is in the summary. The
  /// state must belong to the model (a programming error otherwise: aborts with a message).
  virtual StepSummary Step(RodState* state) = 0;
  virtual const RodModel& model() const = 0;
  /// E.g. "conjugate_gradient(jacobi)", "ceres(levenberg_marquardt,sparse_normal_cholesky)".
  virtual std::string SolverName() const = 0;
  /// The guess of the solves ("none" for solvers that ignore guesses).
  virtual std::string WarmStartName() const = 0;
  /// The effects that run in each step ("gravity", "damping", "external_forces", contacts).
  virtual std::vector<std::string> EffectNames() const = 0;
};

}  // namespace rod
