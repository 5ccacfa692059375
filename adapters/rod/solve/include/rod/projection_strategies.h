// The two ways a step projects the rod constraints onto the predicted state: the linearised
// projection (a global linear system per outer iteration, any linear solver and warm start,
// through warmstart's generic outer loop) and classic XPBD's per-joint nonlinear Gauss-Seidel.
// Both run the contact pass after each outer iteration when a scene has contacts.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "rod/contact_handler.h"
#include "rod/projection_system.h"
#include "rod/rod_model.h"
#include "rod/rod_state.h"
#include "rod/step_context.h"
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
  /// Not owned; nullptr: no contacts.
  void set_contact_handler(ContactHandler* handler) { contacts_ = handler; }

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
  std::string SolverName() const override { return solver_->Name(); }
  std::string WarmStartName() const override;

  /// Not owned; nullptr restores the own warm start.
  void set_warm_start(warmstart::WarmStart* warm_start) { external_warm_start_ = warm_start; }
  /// The coupled contact projection (solver.contact_projection "coupled"): the handler's ground
  /// rows (ContactHandler::EvaluateCoupledRows) join the joints in S (a 1-row block on its
  /// segment, J = [n^T, (rho x n)^T], compliance 0, b = -C). Each outer iteration solves the
  /// linearised complementarity problem of the rows with a primal-dual active-set loop: it starts
  /// from the rows with C < 0, lambda > 0 or in the last final set with C <= tol * length
  /// (hysteresis), and after each solve drops the row with the most negative lambda or else adds
  /// the free rows the correction would push below the ground, and solves again, until neither
  /// happens (lambda >= 0 on the set, linearised C >= 0 off it). dlambda >= -lambda is still
  /// clamped (only a loop that hit its cap can need it). The contact residual (the handler's Violation) is part of the step's violation, so the
  /// loop stops only when joints and contacts are both below the tolerance. No line search (the
  /// handler's multipliers are not saved). Only with a handler that accepts it (SetCoupledGround).
  void set_coupled_contacts(bool coupled);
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
  void ApplyCorrection(const warmstart::Vector& delta_lambda) override;
  // Not with contacts: a trial is evaluated before the contact pass that follows the accepted
  // correction, so its merit would charge the joint correction with penetrations that pass
  // removes (and the handler's impulses, coupled rows' included, are not in the saved iterate).
  bool SupportsLineSearch() const override { return contacts_ == nullptr; }
  void SaveIterate() override;
  void RestoreIterate() override;
  bool AfterCorrection(int outer_iteration) override;
  // Coupled: the first active set, the structure if it changed, the contact Jacobians and b.
  void LinearizeContacts();
  // The structure (if the active set changed), Jacobians and b of the active rows.
  void SetContactRows();
  // C above which a row of the last final set leaves the starting set (m).
  double HysteresisMargin(const CoupledContactRow& row) const;
  // One active-set update from a correction; true if the set changed.
  bool UpdateActiveSet(const warmstart::Vector& delta_lambda);
  // The primal-dual active-set loop: re-solves until the linearised rows are complementary.
  void SolveContactComplementarity(warmstart::Vector* delta_lambda);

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
  // Coupled contacts: every candidate row at the last Evaluate, the active ones in system order
  // (indices into contact_rows_) and the (segment, feature) keys of the structure last set.
  bool coupled_ = false;
  double max_joint_row_scale_ = 0;
  std::vector<ConstraintBlock> joint_blocks_, blocks_;
  std::vector<CoupledContactRow> contact_rows_;
  std::vector<int> active_rows_;
  std::vector<std::uint64_t> structure_keys_, active_keys_;
  // Per candidate row: in the final set of the last solve of this step (the hysteresis).
  std::vector<char> in_final_set_;
  warmstart::Vector complementary_correction_, guess_;
  long long num_active_set_solves_ = 0;  // re-solves of the active-set loop, all steps
  long long num_active_set_cycles_ = 0;  // loops stopped at a set seen before
  std::vector<std::vector<int>> seen_sets_;  // the sets of the current loop
  // The iterate saved for the line search.
  std::vector<Vector3> saved_positions_;
  std::vector<Quaternion> saved_orientations_;
  Eigen::VectorXd saved_multipliers_;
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
