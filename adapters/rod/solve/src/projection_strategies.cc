// The linearised projection over warmstart's outer loop, and per-joint nonlinear Gauss-Seidel
// (see projection_strategies.h).
#include "rod/projection_strategies.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>

#include "rod/rod_kernels.h"
#include "warmstart/scoped_timer.h"

namespace rod {

void ProjectionStrategy::ProjectContacts(const RodStepContext& context, RodState* state,
                                         StepSummary* summary) {
  if (contacts_ == nullptr) return;
  warmstart::ScopedTimer timer(&summary->seconds.contact_projection);
  contacts_->Project(*context.model, context.time_step_in_seconds, state);
}

double ProjectionStrategy::ContactViolation(const RodStepContext& context,
                                            const RodState& state) const {
  return contacts_ != nullptr ? contacts_->Violation(*context.model, state) : 0.0;
}

LinearizedProjection::LinearizedProjection(const RodModel& model,
                                           std::unique_ptr<warmstart::LinearSolver> solver,
                                           std::unique_ptr<warmstart::InnerStopping> stopping,
                                           std::unique_ptr<warmstart::WarmStart> warm_start,
                                           const warmstart::OuterLoopOptions& outer,
                                           OperatorForm form)
    : model_(model),
      solver_(std::move(solver)),
      stopping_(std::move(stopping)),
      warm_start_(std::move(warm_start)),
      outer_(outer) {
  const int num_segments = model.num_segments();
  const int num_joints = model.num_joints();
  system_.Initialize(model, form);
  values_.assign(num_joints, Vector6::Zero());
  jacobians_a_.assign(num_joints, Matrix6::Zero());
  jacobians_b_.assign(num_joints, Matrix6::Zero());
  inverse_masses_.assign(num_segments, Matrix6::Zero());
  segment_corrections_.assign(num_segments, Vector6::Zero());
  rhs_ = warmstart::Vector::Zero(system_.rows());
  row_scales_ = ConstraintRowScales(model);
  max_row_scale_ = row_scales_.size() > 0 ? row_scales_.maxCoeff() : 0.0;
  max_joint_row_scale_ = max_row_scale_;
}

void LinearizedProjection::set_coupled_contacts(bool coupled) {
  coupled_ = coupled;
  // A contact row's weight is 1 / (its segment's length); the inner tolerance cap must cover it.
  max_row_scale_ = max_joint_row_scale_;
  if (coupled_) {
    joint_blocks_ = JointBlocks(model_);
    for (const Segment& segment : model_.segments()) {
      if (!segment.fixed) max_row_scale_ = std::max(max_row_scale_, 1.0 / segment.length);
    }
  }
}

std::string LinearizedProjection::WarmStartName() const {
  if (!solver_->requirements().uses_initial_guess) return "none";
  return (external_warm_start_ != nullptr ? external_warm_start_ : warm_start_.get())->Name();
}

void LinearizedProjection::Project(const RodStepContext& context, RodState* state,
                                   StepSummary* summary) {
  context_ = context;
  context_.state = state;
  state_ = state;
  summary_ = summary;
  if (system_.rows() == 0 && !coupled_contacts()) {
    // Nothing to solve (single-segment rods); the contact passes still run, under the same
    // tolerance and cap as the outer iterations.
    const double tolerance = outer_.violation_tolerance;
    double violation = ContactViolation(context_, *state);
    summary->violations.assign(1, violation);
    for (int j = 0; j < outer_.max_num_outer_iterations && contacts_ != nullptr; ++j) {
      if (tolerance > 0 && violation < tolerance) break;
      ProjectContacts(context_, state_, summary_);
      violation = ContactViolation(context_, *state);
      summary->violations.push_back(violation);
    }
    summary->violation = violation;
    summary->has_tolerance = tolerance > 0;
    summary->converged = tolerance > 0 && violation < tolerance;
    return;
  }
  warmstart::WarmStart& warm_start =
      external_warm_start_ != nullptr ? *external_warm_start_ : *warm_start_;
  in_final_set_.clear();  // the hysteresis is per step
  const warmstart::OuterLoopSummary loop =
      loop_.Run(*this, *solver_, warm_start, *stopping_, outer_);
  last_solve_ = loop.last_solve;
  summary->num_outer_iterations = loop.num_outer_iterations;
  summary->num_inner_iterations = loop.num_inner_iterations;
  summary->inner_iterations_per_outer = loop.inner_iterations_per_outer;
  summary->rhs_norms = loop.rhs_norms;
  summary->num_failed_solves = loop.num_failed_solves;
  summary->num_unconverged_solves = loop.num_unconverged_solves;
  summary->violations = loop.violations;
  summary->violation = loop.final_violation;
  summary->has_tolerance = outer_.violation_tolerance > 0;
  summary->converged = loop.reached_violation_tolerance;
  summary->num_line_search_halvings = loop.num_line_search_halvings;
  summary->num_failed_line_searches = loop.num_failed_line_searches;
  summary->seconds.assemble += loop.linearize_seconds;
  summary->seconds.guess += loop.guess_seconds;
  summary->seconds.solve += loop.solve_seconds;
}

void LinearizedProjection::Evaluate(int) {
  const RodState& state = *state_;
  const double inverse_h2 = 1.0 / (context_.time_step_in_seconds * context_.time_step_in_seconds);
  double violation = 0.0, merit = 0.0;
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Joint& joint = model_.joints()[j];
    EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                  state.positions[joint.b], state.orientations[joint.b], &values_[j], nullptr,
                  nullptr);
    rhs_.segment<6>(6 * j) =
        -values_[j] -
        (joint.compliance * inverse_h2).cwiseProduct(state.multipliers.segment<6>(6 * j));
    const Vector6 scaled = rhs_.segment<6>(6 * j).cwiseProduct(row_scales_.segment<6>(6 * j));
    violation = std::max(violation, scaled.lpNorm<Eigen::Infinity>());
    merit += scaled.squaredNorm();
  }
  // Coupled: the candidate rows at this iterate, for Linearize (active set, b = -C) and
  // ApplyCorrection (the accumulated lambda that bounds dlambda).
  if (coupled_contacts()) contacts_->EvaluateCoupledRows(model_, state, &contact_rows_);
  const double contact_violation = ContactViolation(context_, state);
  violation_ = std::max(violation, contact_violation);
  merit_ = std::sqrt(merit + contact_violation * contact_violation);
}

void LinearizedProjection::Linearize(int outer_iteration) {
  const RodState& state = *state_;
  context_.outer_iteration = outer_iteration;
  system_.set_context(context_);
  for (int s = 0; s < model_.num_segments(); ++s) {
    inverse_masses_[s] = InverseMassMatrix(model_.segments()[s], state.orientations[s]);
  }
  Vector6 value;  // already in rhs_ from Evaluate at this iterate
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Joint& joint = model_.joints()[j];
    EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                  state.positions[joint.b], state.orientations[joint.b], &value,
                  &jacobians_a_[j], &jacobians_b_[j]);
  }
  if (coupled_contacts()) LinearizeContacts();
  system_.Assemble(jacobians_a_, jacobians_b_, inverse_masses_, context_.time_step_in_seconds);
}

void LinearizedProjection::LinearizeContacts() {
  // The first guess of the active set at this iterate: penetrating rows, rows that push, and
  // (hysteresis) rows of the last solve's final set that are not yet separated by more than the
  // margin. ApplyCorrection then solves the complementarity problem of the linearised rows
  // exactly (a primal-dual active-set loop), so this is only where that loop starts.
  const int num_rows = static_cast<int>(contact_rows_.size());
  if (static_cast<int>(in_final_set_.size()) != num_rows) in_final_set_.resize(num_rows, 0);
  active_rows_.clear();
  for (int r = 0; r < num_rows; ++r) {
    const CoupledContactRow& row = contact_rows_[r];
    const double margin = HysteresisMargin(row);
    if (row.value < 0 || row.multiplier > 0 || (in_final_set_[r] && row.value <= margin)) {
      active_rows_.push_back(r);
    }
  }
  SetContactRows();
}

double LinearizedProjection::HysteresisMargin(const CoupledContactRow& row) const {
  // The violation tolerance in the row's units (Violation scales C by 1 / length).
  return outer_.violation_tolerance / row.scale;
}

void LinearizedProjection::SetContactRows() {
  const int num_joints = model_.num_joints();
  const int num_active = static_cast<int>(active_rows_.size());
  active_keys_.clear();
  for (int r : active_rows_) {
    ConstraintKey key;
    key.kind = ConstraintKind::kGroundContact;
    key.first = static_cast<std::uint32_t>(contact_rows_[r].segment);
    key.feature = contact_rows_[r].feature;
    active_keys_.push_back(key.Pack());
  }
  if (active_keys_ != structure_keys_) {
    // Rows appeared or vanished: a new pattern (allocates; the chain solver cannot take it).
    blocks_ = joint_blocks_;
    for (int i = 0; i < num_active; ++i) {
      ConstraintBlock block;
      block.size = 1;
      block.segment_a = contact_rows_[active_rows_[i]].segment;
      block.segment_b = -1;
      block.key = ConstraintKey::Unpack(active_keys_[i]);
      block.lower[0] = 0.0;
      blocks_.push_back(block);
    }
    system_.SetStructure(blocks_, model_, system_.form());
    structure_keys_ = active_keys_;
  }
  jacobians_a_.resize(num_joints + num_active);
  jacobians_b_.resize(num_joints + num_active);
  rhs_.conservativeResize(6 * num_joints + num_active);
  for (int i = 0; i < num_active; ++i) {
    const CoupledContactRow& row = contact_rows_[active_rows_[i]];
    jacobians_a_[num_joints + i].setZero();
    jacobians_a_[num_joints + i].row(0) = row.jacobian.transpose();
    jacobians_b_[num_joints + i].setZero();
    rhs_[6 * num_joints + i] = -row.value;  // compliance 0: no alpha_tilde lambda term
  }
}

bool LinearizedProjection::UpdateActiveSet(const warmstart::Vector& delta_lambda) {
  // One primal-dual active-set update for the linearised rows: drop the active row whose lambda
  // would be the most negative (one at a time: dropping all of them at once over-corrects when
  // neighbouring rows share the load); otherwise add every free row that the correction would
  // push into the ground by more than a small fraction of the tolerance. Returns whether the set
  // changed (then the system must be solved again).
  const int num_joints = model_.num_joints();
  const int first = 6 * num_joints;
  const int num_active = static_cast<int>(active_rows_.size());
  int most_negative = -1;
  double lowest = 0, largest = 0;
  for (int i = 0; i < num_active; ++i) {
    const double lambda = contact_rows_[active_rows_[i]].multiplier + delta_lambda[first + i];
    largest = std::max(largest, std::abs(lambda));
    if (lambda < lowest) lowest = lambda, most_negative = i;
  }
  if (most_negative >= 0 && lowest < -1e-12 * largest) {
    active_rows_.erase(active_rows_.begin() + most_negative);
    return true;
  }
  // The correction's motion of each segment, dp = M^-1 J^T dlambda, for the free rows' gaps.
  for (Vector6& correction : segment_corrections_) correction.setZero();
  for (int i = 0; i < num_active; ++i) {
    const CoupledContactRow& row = contact_rows_[active_rows_[i]];
    segment_corrections_[row.segment] += row.jacobian * delta_lambda[first + i];
  }
  for (int j = 0; j < num_joints; ++j) {
    const Joint& joint = model_.joints()[j];
    segment_corrections_[joint.a].noalias() +=
        jacobians_a_[j].transpose() * delta_lambda.segment<6>(6 * j);
    segment_corrections_[joint.b].noalias() +=
        jacobians_b_[j].transpose() * delta_lambda.segment<6>(6 * j);
  }
  std::vector<char> is_active(contact_rows_.size(), 0);
  for (int r : active_rows_) is_active[r] = 1;
  bool added = false;
  for (int r = 0; r < static_cast<int>(contact_rows_.size()); ++r) {
    if (is_active[r]) continue;
    const CoupledContactRow& row = contact_rows_[r];
    if (model_.segments()[row.segment].fixed) continue;
    const double gap =
        row.value + row.jacobian.dot(inverse_masses_[row.segment] * segment_corrections_[row.segment]);
    if (gap < -0.01 * HysteresisMargin(row)) {
      active_rows_.push_back(r);
      added = true;
    }
  }
  if (added) std::sort(active_rows_.begin(), active_rows_.end());
  return added;
}

void LinearizedProjection::SolveContactComplementarity(warmstart::Vector* delta_lambda) {
  // Re-solve S dlambda = b with the updated set until no active row pulls and no free row
  // penetrates (at the linearisation): the exact solution of the linearised LCP when the loop
  // ends before its cap. Direct solvers make each re-solve exact; iterative ones restart from the
  // previous correction (restricted to the rows still active).
  const int num_joints = model_.num_joints();
  const int first = 6 * num_joints;
  const int max_updates = 4 * static_cast<int>(contact_rows_.size()) + 4;
  seen_sets_.clear();
  seen_sets_.push_back(active_rows_);
  for (int update = 0; update < max_updates; ++update) {
    std::vector<int> previous = active_rows_;
    if (!UpdateActiveSet(*delta_lambda)) break;
    // A set seen before in this loop: the updates cycle (possible, S is not an M-matrix: the
    // rod couples rows with both signs). Keep the last solution; ApplyCorrection clamps it
    // and the next outer iteration starts again from its iterate.
    if (std::find(seen_sets_.begin(), seen_sets_.end(), active_rows_) != seen_sets_.end()) {
      active_rows_ = previous;
      SetContactRows();
      ++num_active_set_cycles_;
      break;
    }
    seen_sets_.push_back(active_rows_);
    // The guess: the joint part and the rows that stay.
    guess_.setZero(first + static_cast<int>(active_rows_.size()));
    guess_.head(first) = delta_lambda->head(first);
    for (int i = 0, k = 0; i < static_cast<int>(active_rows_.size()); ++i) {
      while (k < static_cast<int>(previous.size()) && previous[k] < active_rows_[i]) ++k;
      if (k < static_cast<int>(previous.size()) && previous[k] == active_rows_[i]) {
        guess_[first + i] = (*delta_lambda)[first + k];
      }
    }
    SetContactRows();
    system_.Assemble(jacobians_a_, jacobians_b_, inverse_masses_, context_.time_step_in_seconds);
    warmstart::StoppingCriteria criteria;
    criteria.max_num_iterations = 100000;
    criteria.relative_tolerance = 1e-10;
    criteria.absolute_tolerance =
        outer_.violation_tolerance > 0 ? 0.1 * InnerToleranceCap(outer_.violation_tolerance) : 0.0;
    const warmstart::SolveSummary solve = solver_->Solve(system_, rhs_, criteria, &guess_);
    ++num_active_set_solves_;
    if (solve.termination_type == warmstart::TerminationType::kInvalidInput ||
        !guess_.allFinite() || guess_.size() != rhs_.size()) {
      break;
    }
    *delta_lambda = guess_;
  }
}

double LinearizedProjection::InnerToleranceCap(double violation_tolerance) const {
  // |w_i r_i| <= max(w) ||r||_2: a linear residual below tol / (2 max w) leaves at most half the
  // tolerance to the linearisation, so a solve that stops there has done what the outer
  // tolerance needs and no more is wasted on it.
  return max_row_scale_ > 0 ? 0.5 * violation_tolerance / max_row_scale_
                            : std::numeric_limits<double>::infinity();
}

void LinearizedProjection::SaveIterate() {
  saved_positions_ = state_->positions;
  saved_orientations_ = state_->orientations;
  saved_multipliers_ = state_->multipliers;
}

void LinearizedProjection::RestoreIterate() {
  state_->positions = saved_positions_;
  state_->orientations = saved_orientations_;
  state_->multipliers = saved_multipliers_;
}

void LinearizedProjection::ApplyCorrection(const warmstart::Vector& correction) {
  RodState* state = state_;
  const bool coupled = coupled_contacts();
  const warmstart::Vector* corrected = &correction;
  if (coupled && !contact_rows_.empty()) {
    complementary_correction_ = correction;
    SolveContactComplementarity(&complementary_correction_);
    corrected = &complementary_correction_;
    // Hysteresis: the final set is where the next outer iteration's set starts.
    std::fill(in_final_set_.begin(), in_final_set_.end(), 0);
    for (int r : active_rows_) in_final_set_[r] = 1;
  }
  const warmstart::Vector& delta_lambda = *corrected;
  if (coupled) {
    state->multipliers += delta_lambda.head(6 * model_.num_joints());
  } else {
    state->multipliers += delta_lambda;
  }
  for (Vector6& correction : segment_corrections_) correction.setZero();
  if (coupled) {
    // Contact rows: lambda + dlambda >= 0. A clamped row pushes less than the solve asked; the
    // next outer iteration sees its C and its lambda = 0 and re-decides it.
    const int first = 6 * model_.num_joints();
    for (int i = 0; i < static_cast<int>(active_rows_.size()); ++i) {
      CoupledContactRow& row = contact_rows_[active_rows_[i]];
      const double delta = std::max(delta_lambda[first + i], -row.multiplier);
      if (delta == 0) continue;
      contacts_->AddToCoupledMultiplier(active_rows_[i], delta);
      row.multiplier += delta;
      segment_corrections_[row.segment] += row.jacobian * delta;
    }
  }
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Joint& joint = model_.joints()[j];
    segment_corrections_[joint.a].noalias() +=
        jacobians_a_[j].transpose() * delta_lambda.segment<6>(6 * j);
    segment_corrections_[joint.b].noalias() +=
        jacobians_b_[j].transpose() * delta_lambda.segment<6>(6 * j);
  }
  for (int s = 0; s < model_.num_segments(); ++s) {
    if (model_.segments()[s].fixed) continue;
    const Vector6 dp = inverse_masses_[s] * segment_corrections_[s];
    state->positions[s] += dp.head<3>();
    ApplyRotation(dp.tail<3>(), &state->orientations[s]);
  }
}

bool LinearizedProjection::AfterCorrection(int) {
  if (contacts_ == nullptr) return false;
  ProjectContacts(context_, state_, summary_);
  return true;
}

NonlinearGaussSeidelProjection::NonlinearGaussSeidelProjection(
    const RodModel& model, const warmstart::OuterLoopOptions& outer)
    : model_(model), outer_(outer), row_scales_(ConstraintRowScales(model)) {}

void NonlinearGaussSeidelProjection::Project(const RodStepContext& context, RodState* state,
                                             StepSummary* summary) {
  const double h = context.time_step_in_seconds;
  const double tolerance = outer_.violation_tolerance;
  summary->has_tolerance = tolerance > 0;
  auto measure = [&]() {
    warmstart::ScopedTimer timer(&summary->seconds.assemble);
    ConstraintResidual(model_, *state, h, &residual_);
    const double joint_violation =
        residual_.size() > 0 ? residual_.cwiseProduct(row_scales_).lpNorm<Eigen::Infinity>() : 0.0;
    const double violation = std::max(joint_violation, ContactViolation(context, *state));
    summary->violations.push_back(violation);
    return violation;
  };
  double violation = measure();
  for (int j = 0;; ++j) {
    if (tolerance > 0 && violation < tolerance) {
      summary->converged = true;
      break;
    }
    if (j == outer_.max_num_outer_iterations) break;
    if (model_.num_joints() > 0) {
      warmstart::ScopedTimer timer(&summary->seconds.solve);
      summary->num_failed_local_solves += Sweep(h, state);
      ++summary->num_inner_iterations;
      summary->inner_iterations_per_outer.push_back(1);
      ++summary->num_outer_iterations;
    }
    ProjectContacts(context, state, summary);
    violation = measure();
  }
  summary->violation = violation;
}

int NonlinearGaussSeidelProjection::Sweep(double time_step_in_seconds, RodState* state) const {
  const double inverse_h2 = 1.0 / (time_step_in_seconds * time_step_in_seconds);
  int num_failed = 0;
  Vector6 value;
  Matrix6 jacobian_a, jacobian_b;
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Joint& joint = model_.joints()[j];
    EvaluateJoint(joint, state->positions[joint.a], state->orientations[joint.a],
                  state->positions[joint.b], state->orientations[joint.b], &value, &jacobian_a,
                  &jacobian_b);
    const Matrix6 inverse_mass_a =
        InverseMassMatrix(model_.segments()[joint.a], state->orientations[joint.a]);
    const Matrix6 inverse_mass_b =
        InverseMassMatrix(model_.segments()[joint.b], state->orientations[joint.b]);
    const Vector6 alpha = joint.compliance * inverse_h2;
    // Products one at a time: Eigen evaluates a fixed-size triple product lazily, 2-5x slower.
    const Matrix6 weighted_a = jacobian_a * inverse_mass_a;
    const Matrix6 weighted_b = jacobian_b * inverse_mass_b;
    Matrix6 local;
    local.noalias() = weighted_a * jacobian_a.transpose();
    local.noalias() += weighted_b * jacobian_b.transpose();
    local.diagonal() += alpha;
    const Vector6 rhs = -value - alpha.cwiseProduct(state->multipliers.segment<6>(6 * j));
    // 64-byte aligned: the factorisation's vectorisation (and so its rounding) depends on the
    // address mod 64, which on the stack would vary with the caller.
    alignas(64) const Eigen::LLT<Matrix6> factor(local);
    if (factor.info() != Eigen::Success) {
      ++num_failed;
      continue;
    }
    const Vector6 delta = factor.solve(rhs);
    if (!delta.allFinite()) {
      ++num_failed;
      continue;
    }
    state->multipliers.segment<6>(6 * j) += delta;
    if (!model_.segments()[joint.a].fixed) {
      const Vector6 dp = weighted_a.transpose() * delta;
      state->positions[joint.a] += dp.head<3>();
      ApplyRotation(dp.tail<3>(), &state->orientations[joint.a]);
    }
    if (!model_.segments()[joint.b].fixed) {
      const Vector6 dp = weighted_b.transpose() * delta;
      state->positions[joint.b] += dp.head<3>();
      ApplyRotation(dp.tail<3>(), &state->orientations[joint.b]);
    }
  }
  return num_failed;
}

}  // namespace rod
