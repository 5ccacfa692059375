// The two ways a step projects the rod constraints onto the predicted state: the linearised
// projection (a global linear system per outer iteration, any linear solver and warm start,
// through warmstart's generic outer loop) and classic XPBD's per-joint nonlinear Gauss-Seidel.
// Both run the contact pass after each outer iteration when a scene has contacts.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "rod/block_tridiagonal_solver.h"
#include "rod/contact_handler.h"
#include "rod/projection_system.h"
#include "rod/rod_model.h"
#include "rod/rod_state.h"
#include "rod/step_context.h"
#include "rod/step_options.h"
#include "rod/stepper.h"
#include "warmstart/inner_stopping.h"
#include "warmstart/linear_solver.h"
#include "warmstart/outer_loop.h"
#include "warmstart/warm_start.h"

namespace rod {

class ProjectionStrategy {
 public:
  virtual ~ProjectionStrategy() = default;
  /// Projects the constraints of `state` (the prediction p*, multipliers zero) in place, given
  /// the step's `context` (model, previous state, h; state and outer_iteration are set by the
  /// strategy). Fills the iteration counts and the assemble, guess, solve and
  /// contact_projection seconds of *summary.
  virtual void Project(const RodStepContext& context, RodState* state, StepSummary* summary) = 0;
  /// The solver's name, e.g. "conjugate_gradient(jacobi)" or "xpbd_gauss_seidel".
  virtual std::string SolverName() const = 0;
  virtual std::string WarmStartName() const = 0;
  /// Split steps (SimulatorOptions::max_substeps): SaveStepStart remembers what this strategy
  /// carries from one step into the next, RestoreStepStart returns to it before an attempt runs
  /// again (as ContactHandler's of the same names). Default: nothing (it carries nothing).
  virtual void SaveStepStart() {}
  virtual void RestoreStepStart() {}
  /// Not owned; nullptr: no contacts.
  void set_contact_handler(ContactHandler* handler) { contacts_ = handler; }
  /// > 0: a projection whose line search finds no decrease this many outer iterations in a row
  /// stops there, unconverged (StepSummary::num_stalled_projections); 0: it runs to its cap.
  /// Strategies without a line search ignore it.
  virtual void set_stop_when_stalled(int failed_line_searches) { (void)failed_line_searches; }

 protected:
  /// The contact pass after outer iteration j (timed as contact_projection).
  void ProjectContacts(const RodStepContext& context, RodState* state, StepSummary* summary);

  // The handler's Violation at `state` (0 without a handler).
  double ContactViolation(const RodStepContext& context, const RodState& state) const;
  ContactHandler* contacts_ = nullptr;
};

/// Per outer iteration: linearise (C, J, M^-1), assemble S and b = -C - alpha_tilde lambda, solve
/// S dlambda = b from the warm start's guess to the inner stopping policy's target, then
/// lambda += dlambda, dp = M^-1 J^T dlambda, x += dx, q <- normalize(q + G(q) dphi).
class LinearizedProjection final : public ProjectionStrategy, private warmstart::LinearizedProblem {
 public:
  /// Takes the solver, the stopping policy and the (classical, per-outer-iteration) warm start.
  LinearizedProjection(const RodModel& model, std::unique_ptr<warmstart::LinearSolver> solver,
                       std::unique_ptr<warmstart::InnerStopping> stopping,
                       std::unique_ptr<warmstart::WarmStart> warm_start,
                       const warmstart::OuterLoopOptions& outer, OperatorForm form);
  void Project(const RodStepContext& context, RodState* state, StepSummary* summary) override;
  std::string SolverName() const override {
    return contact_solver_ == ContactSolver::kContactSpace && coupled_contacts()
               ? solver_->Name() + " + contact_space(projected_gauss_seidel)"
               : solver_->Name();
  }
  std::string WarmStartName() const override;
  /// What a step carries into the next: the joints' multipliers and impulses of the last
  /// projection (multiplier_warm_start kAll) and the coupled contact rows of the system's
  /// structure (pattern_keys_, which decide the pattern S is factorised with, and so its
  /// round-off). The active sets' hysteresis and the slipping contacts are per projection
  /// (cleared by Project). Not part of it: the linear solver's guesses (the classical or
  /// set_warm_start's warm start, deflated_cg's recycled space), which observe every solve, an
  /// abandoned attempt's as well; they change an iterative solve's iterations and round-off, not
  /// what it converges to, and a direct solver uses none.
  void SaveStepStart() override;
  void RestoreStepStart() override;

  /// Not owned; nullptr restores the own warm start.
  void set_warm_start(warmstart::WarmStart* warm_start) { external_warm_start_ = warm_start; }
  void set_stop_when_stalled(int failed_line_searches) override {
    outer_.max_consecutive_failed_line_searches = failed_line_searches;
  }
  /// The coupled contact projection (solver.contact_projection "coupled"): the handler's contact
  /// rows (ContactHandler::EvaluateCoupledRows: per contact point a normal row and two friction
  /// rows, 1-row blocks on the ground segment or on both segments of a rod pair) join the joints
  /// in S. Each outer iteration solves the linearised complementarity problem of the rows with a
  /// primal-dual active-set loop (SolveContactComplementarity): normal rows keep lambda >= 0,
  /// sticking contacts stay in Coulomb's cone or start to slip, slipping contacts are held at
  /// their kinetic friction target. PrepareCorrection turns the result into one dlambda per
  /// candidate row, so the outer loop's line search scales it; the handler's multipliers are
  /// part of the saved iterate. The contact residual (the handler's Violation and the sticking
  /// friction rows) is part of the step's violation. Only with a handler that accepts it
  /// (SetCoupledContacts). docs/contacts.md, "Coupled contacts".
  void set_coupled_contacts(bool coupled);
  /// An unconverged step ends at its iterate of smallest merit (warmstart::LinearizedProblem::
  /// SupportsBestIterate; default true, with coupled or no contacts); false: at its last one.
  void set_end_at_best_iterate(bool end_at_best) { end_at_best_ = end_at_best; }
  /// Where each step's multipliers start (MultiplierWarmStart, step_options.h): kContacts and
  /// kAll recall the coupled contact rows' values of the previous step
  /// (ContactHandler::RecallCoupledMultipliers), kAll also the joints' (those this object ended
  /// its last projection with); the state moves by M^-1 J^T lambda. Kept only if it lowers the
  /// merit below the cold start's, and a step that does not converge runs again from the other
  /// start, keeping the run that ends lower (StepSummary::num_multiplier_warm_start_retries;
  /// both runs are counted).
  void set_multiplier_warm_start(MultiplierWarmStart start) { multiplier_warm_start_ = start; }
  /// How each coupled outer iteration solves its contact rows (ContactSolver, step_options.h):
  /// the active-set loop over S (default) or the projected solve in contact space
  /// (SolveInContactSpace). kContactSpace needs a model whose joints form chains (no junctions)
  /// and a direct solver (checked by RodSimulator::Create).
  void set_contact_solver(ContactSolver solver) { contact_solver_ = solver; }
  /// The learned whole-step start (docs/learned_warm_start.md, "The step's whole correction"):
  /// with multiplier_warm_start kAll and without coupled contacts, each step that recalls the
  /// joints' multipliers asks `predictor` for the step's final joint multipliers, as its guess
  /// for the first outer iteration's system at the prediction (S and b at p*, lambda = 0), and
  /// starts from that guess instead of the previous step's lambda: the same impulses
  /// M^-1 J^T lambda, the same merit safeguard (a guess worse than the cold start is undone) and
  /// the same retry. The predictor observes each step's final multipliers (its base for the
  /// next step). Its time is part of the step's guess seconds, as the whole start's is. Not
  /// owned; nullptr (the default): the previous step's lambda.
  void set_step_start_predictor(warmstart::WarmStart* predictor) { step_predictor_ = predictor; }
  /// false (default): a step that starts from recalled or predicted multipliers solves to its
  /// stopping policy's targets for the right-hand sides it meets, so per_step's rtol is relative
  /// to the first outer iteration's b at that start, which a good start makes small (a tighter
  /// absolute target than a cold step's). true: the first solve's target is the cold start's,
  /// rtol ||b_cold|| absolute (b_cold: b at the prediction with lambda = 0), and the policy's
  /// later targets follow from that norm: the step is solved to a cold step's accuracy whatever
  /// its start. Without coupled contacts only (with them it is ignored).
  void set_tolerance_from_cold_start(bool cold) { tolerance_from_cold_start_ = cold; }
  bool coupled_contacts() const { return coupled_ && contacts_ != nullptr; }
  const ProjectionSystem& projection_system() const { return system_; }
  const warmstart::SolveSummary& last_solve_summary() const { return last_solve_; }
  /// Coupled: the active-set loop's extra solves, and the loops it stopped at a repeated set
  /// (counted over all steps).
  long long num_active_set_solves() const { return num_active_set_solves_; }
  long long num_active_set_cycles() const { return num_active_set_cycles_; }

 private:
  // warmstart::LinearizedProblem. Violation and Merit are the inf- and 2-norm of the scaled
  // residual w (C + alpha_tilde lambda) (ConstraintRowScales).
  void Evaluate(int iterate) override;
  void Linearize(int outer_iteration) override;
  const warmstart::LinearOperator& system() const override { return system_; }
  const warmstart::Vector& rhs() const override { return rhs_; }
  double Violation() const override { return violation_; }
  double Merit() const override { return merit_; }
  double InnerToleranceCap(double violation_tolerance) const override;
  // Coupled: solves the contact rows' complementarity problem and returns the joints' dlambda
  // followed by one dlambda per candidate contact row.
  void PrepareCorrection(warmstart::Vector* correction) override;
  void ApplyCorrection(const warmstart::Vector& correction) override;
  // Not with alternating contacts: a trial is evaluated before the contact pass that follows
  // the accepted correction, so its merit would charge the joint correction with penetrations
  // that pass removes. Coupled: the contact rows are part of the correction and the handler's
  // multipliers part of the saved iterate.
  bool SupportsLineSearch() const override { return contacts_ == nullptr || coupled_contacts(); }
  void SaveIterate() override { SaveIterate(kLineSearchSlot); }
  void RestoreIterate() override { RestoreIterate(kLineSearchSlot); }
  // An unconverged step ends at its best iterate (the same condition: the alternation's contact
  // pass keeps state of its own that no slot holds).
  bool SupportsBestIterate() const override { return end_at_best_ && SupportsLineSearch(); }
  void SaveBestIterate() override { SaveIterate(kBestSlot); }
  void RestoreBestIterate() override { RestoreIterate(kBestSlot); }
  static constexpr int kLineSearchSlot = 0, kBestSlot = 1, kColdSlot = 2, kFirstRunSlot = 3;
  void SaveIterate(int slot);
  void RestoreIterate(int slot);
  bool AfterCorrection(int outer_iteration) override;
  // The multiplier warm start (set_multiplier_warm_start) at the start of Project: kWarm if the
  // state now starts from the recalled multipliers, kCold if the safeguard undid them, kNoRecall
  // if there was nothing to recall. The cold start is in slot kColdSlot unless kNoRecall.
  enum class MultiplierStart : std::uint8_t { kNoRecall, kWarm, kCold };
  MultiplierStart StartFromPreviousMultipliers();
  // Whether this step can recall anything (joints with a previous step, or coupled contacts),
  // and the joints' part of that.
  bool RecallsMultipliers() const;
  bool RecallsJointMultipliers() const;
  // Sets the recalled multipliers and moves the state by their impulses (false: none recalled).
  bool ApplyRecalledImpulses();
  // The learned whole-step start (set_step_start_predictor): at the prediction with lambda = 0,
  // sets the joints' multipliers to the predictor's guess of the step's final ones (the previous
  // step's lambda if the guess has another size). Forms S and b there as outer iteration 0 would.
  void PredictStepMultipliers();
  // The stopping policy of a run of the outer loop that starts warm (`warm`) or cold: stopping_
  // itself, or with set_tolerance_from_cold_start its targets measured from the cold start's b.
  warmstart::InnerStopping& RunStopping(bool warm);
  // A coupled contact row: in S, or out of it at lambda = 0 (dlambda = -lambda prescribed).
  enum class RowState : std::uint8_t { kActive, kAtLower };
  // Coupled: the first sets, the structure if it changed, the contact Jacobians and b.
  void LinearizeContacts();
  // M^-1 per segment and the joints' Jacobians, at the current state (Linearize, and the
  // joints' recalled start at the prediction).
  void UpdateInverseMasses();
  void UpdateJointJacobians();
  // The structure (if the candidate rows changed), Jacobians and b of the rows in S (rows out
  // of S decoupled), b less the effect of the prescribed rows.
  void SetContactRows();
  // A normal row in or out of S, and its friction rows with it (in S only while sticking).
  void SetNormalRowState(int normal_row, RowState state);
  // dlambda of a row out of S (its target less lambda); 0 for a row in S.
  double PrescribedDelta(int row) const;
  // The kinetic friction targets of a slipping contact's friction rows (true if they moved).
  bool SetKineticFriction(int normal_row, double normal_multiplier);
  // The candidate contact rows' part of Violation (CoupledRowsViolation in the .cc says what).
  double CoupledRowsViolation(const RodState& state) const;
  // C above which a row of the last final set leaves the starting set (m).
  double HysteresisMargin(const CoupledContactRow& row) const;
  // J M^-1 J^T of a contact row at this linearisation.
  double RowInverseMass(const CoupledContactRow& row) const;
  // J^T delta_lambda of the joint rows added to the per-segment generalised impulses.
  // Scales a prepared coupled correction (joints, then every candidate row) so that no segment
  // end moves by more than kMaxCorrectionPerLength of its segment's length.
  void LimitCorrection(warmstart::Vector* prepared);
  void AddJointImpulses(const warmstart::Vector& delta_lambda,
                        std::vector<Vector6>* impulses) const;
  // x += (M^-1 impulse)_s, q <- normalize(q + G(q) dphi) for every free segment, with
  // inverse_masses_.
  void MoveSegments(const std::vector<Vector6>& impulses);
  // J^T delta of a contact row added to the per-segment generalised impulses.
  static void AddRowImpulse(const CoupledContactRow& row, double delta,
                            std::vector<Vector6>* impulses);
  // One update of the sets from a correction; true if they changed.
  /// `joins_allowed` false: no row out of S joins it (after a cycle, so that the loop ends).
  bool UpdateActiveSet(const warmstart::Vector& delta_lambda, bool joins_allowed);
  // The primal-dual active-set loop: re-solves until the linearised rows are complementary.
  void SolveContactComplementarity(warmstart::Vector* delta_lambda);
  // ContactSolver::kContactSpace. `correction`: S_jj^-1 b_j (the outer loop's solve of the
  // joints-only system) in, the prepared correction (joints, then every candidate row) out.
  bool contact_space() const { return contact_solver_ == ContactSolver::kContactSpace; }
  void SolveInContactSpace(warmstart::Vector* correction);
  // The joints' runs (consecutive joints sharing a segment) and each segment's run (-1: none).
  void SetJointRuns();
  // Forms W and b~ of the candidate rows (contact_space_*), timed as forming.
  bool FormContactSpaceSystem(const warmstart::Vector& joint_solution);
  // Projected block Gauss-Seidel on W; returns the sweeps taken (negative: not converged).
  int SweepContactSpace(double tolerance);
  // A contact's two friction rows in contact space: their 2x2 block of W and their accumulated
  // multipliers at the sweep's iterate (the rows after `normal_row`).
  struct FrictionBlock {
    double w11 = 0, w12 = 0, w22 = 0, lambda1 = 0, lambda2 = 0;
  };
  FrictionBlock ContactSpaceFrictionBlock(int normal_row) const;
  // Row r's residual b~_r - (W dl)_r at contact_space_delta_.
  double ContactSpaceGap(int r) const;
  // Row r's column of S_jc in joint run `run` (contact_space_columns_), or nullptr.
  struct ContactSpaceColumn;
  ContactSpaceColumn* ContactSpaceColumnIn(int r, int run);
  // The natural-map residual of the contact-space problem at contact_space_delta_, its largest
  // row times the row's scale (the units of the step's violation).
  double ContactSpaceResidual();

  const RodModel& model_;
  std::unique_ptr<warmstart::LinearSolver> solver_;
  std::unique_ptr<warmstart::InnerStopping> stopping_;
  std::unique_ptr<warmstart::WarmStart> warm_start_;
  warmstart::WarmStart* external_warm_start_ = nullptr;
  warmstart::OuterLoopOptions outer_;
  warmstart::OuterLoop loop_;
  ProjectionSystem system_;
  warmstart::SolveSummary last_solve_;
  // The step being projected (valid during Project).
  RodStepContext context_;
  RodState* state_ = nullptr;
  StepSummary* summary_ = nullptr;
  std::vector<Vector6> values_;
  std::vector<Matrix6> jacobians_a_, jacobians_b_, inverse_masses_;
  warmstart::Vector rhs_;
  std::vector<Vector6> segment_corrections_;
  Eigen::VectorXd row_scales_;
  double max_row_scale_ = 0;
  double violation_ = 0, merit_ = 0;
  // Coupled contacts: every candidate row at the last Evaluate, the state of each (in S, or out
  // of it at lambda = 0, with dlambda = -lambda prescribed), the rows in S in system order
  // (indices into contact_rows_) and the keys of the structure last set.
  static constexpr int kMaxActiveSetUpdates = 50;  // re-solves per outer iteration
  static constexpr double kContactRegularization = 1e-6;  // see SetContactRows
  bool coupled_ = false;
  double max_joint_row_scale_ = 0;
  std::vector<ConstraintBlock> joint_blocks_, blocks_;
  std::vector<CoupledContactRow> contact_rows_;
  std::vector<RowState> row_state_;
  std::vector<char> slipping_;          // per normal row: its contact slipped in this step
  // Per row out of S: the lambda it is held at (0, or kinetic friction for a slipping contact's
  // first friction row).
  std::vector<double> friction_targets_;
  bool targets_changed_ = false;  // the last UpdateActiveSet moved only kinetic targets
  static constexpr double kFrictionTargetTolerance = 1e-6;
  std::vector<double> new_multipliers_;  // lambda + dlambda of the last solve
  std::vector<Vector6> prescribed_motion_;  // per segment: M^-1 J^T dlambda of rows at a bound
  warmstart::Vector joint_rhs_;             // the joints' b at this iterate
  std::vector<int> active_rows_;
  // Per candidate row: its key (ContactRowKey), whether it is in the structure (pattern_keys_)
  // and its row in S then (-1 if not); the keys of the rows of the structure (the rows of S
  // when a row last joined it from outside the structure, sorted; see SetContactRows) and of the
  // structure last set (in system order).
  std::vector<std::uint64_t> row_keys_;
  std::vector<char> in_pattern_;
  std::vector<int> system_row_, previous_system_row_;
  std::vector<std::uint64_t> pattern_keys_, structure_keys_, structure_keys_scratch_;
  // Per candidate row: in the final set of the last solve of this step (the hysteresis).
  std::vector<char> in_final_set_;
  warmstart::Vector prepared_, guess_, mapped_guess_;
  std::vector<CoupledContactRow> linearized_rows_;  // contact_rows_ at the last Linearize
  long long num_active_set_solves_ = 0;  // re-solves of the active-set loop, all steps
  long long num_active_set_cycles_ = 0;  // loops that returned to a state seen before
  std::vector<std::vector<RowState>> seen_states_;  // the states of the current loop
  // The iterates saved for the line search and the best one (slots kLineSearchSlot, kBestSlot;
  // the contact handler keeps its multipliers in its slots of the same numbers).
  struct SavedIterate {
    std::vector<Vector3> positions;
    std::vector<Quaternion> orientations;
    Eigen::VectorXd multipliers;
  };
  SavedIterate saved_[ContactHandler::kNumMultiplierSlots];
  bool end_at_best_ = true;
  MultiplierWarmStart multiplier_warm_start_ = MultiplierWarmStart::kNone;
  Eigen::VectorXd previous_joint_multipliers_;  // the joints' lambda at the end of the last step
  warmstart::WarmStart* step_predictor_ = nullptr;  // set_step_start_predictor; not owned
  warmstart::Vector step_guess_;                    // its last guess
  bool tolerance_from_cold_start_ = false;
  double cold_rhs_norm_ = 0;  // ||b|| at the prediction with lambda = 0, at the step's start
  std::unique_ptr<warmstart::InnerStopping> cold_reference_stopping_;
  // SaveStepStart's copies of what a step carries into the next.
  struct StepStart {
    Eigen::VectorXd previous_joint_multipliers;
    std::vector<std::uint64_t> pattern_keys;
  };
  StepStart step_start_;
  // ContactSolver::kContactSpace: S_jj's factor (its runs are independent, so a solve restricted
  // to one run is exact), the runs [run_first_[k], run_first_[k + 1]) of joints, each segment's
  // run, and per candidate row: b~, the rows of W (columns and values, the diagonal first), the
  // runs it touches with its column of S_jc there (sparse: the joints of its segments) and
  // Y = S_jj^-1 S_jc restricted to the run; dlambda of the rows, and which rows are solved.
  ContactSolver contact_solver_ = ContactSolver::kActiveSet;
  static constexpr int kMaxContactSpaceSweeps = 500;
  static constexpr int kContactSpaceResidualInterval = 5;
  BlockTridiagonalSolver joint_factor_;
  std::vector<int> run_first_, segment_run_;
  std::vector<std::vector<int>> segment_joints_;  // per segment: the joints that act on it
  std::vector<Vector6> contact_space_motion_a_, contact_space_motion_b_;  // M^-1 J^T per row
  struct ContactSpaceColumn {
    int run = -1;
    std::vector<int> joints;          // joints of the row's segments in the run
    std::vector<Vector6> entries;     // S_{joint, row} for those joints
    Eigen::VectorXd solution;         // Y = S_jj^-1 S_jc over the run's joints (6 per joint)
  };
  std::vector<std::vector<ContactSpaceColumn>> contact_space_columns_;  // per candidate row
  std::vector<std::vector<int>> run_rows_, segment_rows_;
  std::vector<std::vector<std::pair<int, double>>> contact_space_matrix_;  // rows of W
  Eigen::VectorXd contact_space_rhs_, contact_space_delta_;
  std::vector<char> contact_space_free_;  // per row: solved (1) or held at lambda = 0 (0)
  std::vector<int> contact_space_column_position_;  // scratch: column -> entry in a row of W
};

/// Classic XPBD: each outer iteration is one Gauss-Seidel sweep over the joints, each joint's
/// 6x6 local system solved exactly at the current poses; no global system, no warm start. With
/// an outer tolerance the sweeps stop once the scaled residual max |w (C + alpha_tilde lambda)|
/// is below it (and the step counts as unconverged if the sweeps run out first). A joint whose
/// local system is not positive definite (or gives a non-finite correction) is skipped in that
/// sweep and counted (StepSummary::num_failed_local_solves).
class NonlinearGaussSeidelProjection final : public ProjectionStrategy {
 public:
  NonlinearGaussSeidelProjection(const RodModel& model, const warmstart::OuterLoopOptions& outer);
  void Project(const RodStepContext& context, RodState* state, StepSummary* summary) override;
  std::string SolverName() const override { return "xpbd_gauss_seidel"; }
  std::string WarmStartName() const override { return "none"; }

 private:
  /// One sweep; returns the number of joints whose local solve failed.
  int Sweep(double time_step_in_seconds, RodState* state) const;

  const RodModel& model_;
  warmstart::OuterLoopOptions outer_;
  Eigen::VectorXd residual_, row_scales_;
};

}  // namespace rod
