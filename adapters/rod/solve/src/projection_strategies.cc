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

namespace {

// The trust region of a coupled correction: in one outer iteration a joint's two points move
// apart by at most this fraction of the shorter segment's length plus the joint's gap
// (LimitCorrection).
constexpr double kMaxJointMotionPerLength = 0.5;

// J M^-1 J^T of a contact row for its segments' inverse masses (`inverse_mass_b` null for a
// ground row).
double ContactRowInverseMass(const CoupledContactRow& row, const Matrix6& inverse_mass_a,
                             const Matrix6* inverse_mass_b) {
  double w = row.jacobian.dot(inverse_mass_a * row.jacobian);
  if (inverse_mass_b != nullptr) w += row.jacobian_b.dot(*inverse_mass_b * row.jacobian_b);
  return w;
}

// The identity of a coupled contact row across outer iterations and steps.
std::uint64_t ContactRowKey(const CoupledContactRow& row) {
  ConstraintKey key;
  key.first = static_cast<std::uint32_t>(row.segment);
  key.feature = row.feature;
  if (row.segment_b >= 0) {
    key.kind = ConstraintKind::kRodContact;
    key.second = static_cast<std::uint32_t>(row.segment_b);
  } else {
    key.kind = ConstraintKind::kGroundContact;
  }
  return key.Pack();
}

// The summary of a solve redone after an abandoned one: the kept run's result and iterates after
// the abandoned run's, the costs of both.
warmstart::OuterLoopSummary AfterAbandonedRun(const warmstart::OuterLoopSummary& abandoned,
                                              warmstart::OuterLoopSummary kept) {
  const auto prepend = [](const auto& first, auto* list) {
    list->insert(list->begin(), first.begin(), first.end());
  };
  kept.num_outer_iterations += abandoned.num_outer_iterations;
  kept.num_inner_iterations += abandoned.num_inner_iterations;
  prepend(abandoned.inner_iterations_per_outer, &kept.inner_iterations_per_outer);
  prepend(abandoned.rhs_norms, &kept.rhs_norms);
  kept.final_iterate += static_cast<int>(abandoned.violations.size());
  prepend(abandoned.violations, &kept.violations);
  kept.initial_violation = abandoned.initial_violation;
  kept.num_failed_solves += abandoned.num_failed_solves;
  kept.num_unconverged_solves += abandoned.num_unconverged_solves;
  kept.num_line_search_halvings += abandoned.num_line_search_halvings;
  kept.num_failed_line_searches += abandoned.num_failed_line_searches;
  kept.linearize_seconds += abandoned.linearize_seconds;
  kept.guess_seconds += abandoned.guess_seconds;
  kept.solve_seconds += abandoned.solve_seconds;
  return kept;
}

// The projected Gauss-Seidel update of a contact's two friction rows in contact space: the
// accumulated impulse (lambda1, lambda2) moved by W_tt^-1 g (W_tt = [w11 w12; w12 w22] the
// rows' block of W, g their residual b~ - W dl) and projected onto the disc of `radius`
// (mu lambda_n). A singular block leaves the impulse where it is before the projection.
void ProjectFrictionImpulse(double w11, double w12, double w22, double g1, double g2,
                            double radius, double* lambda1, double* lambda2) {
  const double determinant = w11 * w22 - w12 * w12;
  if (determinant > 0) {
    *lambda1 += (w22 * g1 - w12 * g2) / determinant;
    *lambda2 += (w11 * g2 - w12 * g1) / determinant;
  }
  const double length = std::hypot(*lambda1, *lambda2);
  if (length > radius) {
    const double shrink = length > 0 ? radius / length : 0.0;
    *lambda1 *= shrink;
    *lambda2 *= shrink;
  }
}

// The inner stopping of a run that starts from recalled or predicted multipliers, measured from
// the cold start's right-hand side (LinearizedProjection::set_tolerance_from_cold_start): the
// first solve gets the absolute target the policy gives a first system of norm ||b_cold||, and
// the later ones the policy's own targets after that first norm.
class ColdReferenceStopping final : public warmstart::InnerStopping {
 public:
  ColdReferenceStopping(warmstart::InnerStopping* inner, const double* cold_rhs_norm)
      : inner_(inner), cold_rhs_norm_(cold_rhs_norm) {}
  void Begin() override { inner_->Begin(); }
  warmstart::StoppingCriteria Next(int outer_iteration, double rhs_norm) override {
    if (outer_iteration != 0) return inner_->Next(outer_iteration, rhs_norm);
    warmstart::StoppingCriteria criteria = inner_->Next(0, *cold_rhs_norm_);
    criteria.absolute_tolerance = std::max(criteria.absolute_tolerance,
                                           criteria.relative_tolerance * *cold_rhs_norm_);
    criteria.relative_tolerance = 0;
    return criteria;
  }
  std::string Name() const override { return inner_->Name(); }

 private:
  warmstart::InnerStopping* inner_;
  const double* cold_rhs_norm_;
};

}  // namespace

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
  prescribed_motion_.assign(num_segments, Vector6::Zero());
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

void LinearizedProjection::SaveStepStart() {
  step_start_.previous_joint_multipliers = previous_joint_multipliers_;
  step_start_.pattern_keys = pattern_keys_;
}

void LinearizedProjection::RestoreStepStart() {
  // structure_keys_ stays: it names the structure system_ holds now, and SetContactRows sets the
  // structure again when the restored pattern differs from it.
  previous_joint_multipliers_ = step_start_.previous_joint_multipliers;
  pattern_keys_ = step_start_.pattern_keys;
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
  in_final_set_.clear();  // the hysteresis and the slipping contacts are per step
  slipping_.clear();
  MultiplierStart start = MultiplierStart::kNoRecall;
  if (multiplier_warm_start_ != MultiplierWarmStart::kNone) {
    // The start is the step's guess: its cost (the merit checks, the impulses, a learned
    // prediction) counts as guess time.
    warmstart::ScopedTimer timer(&summary->seconds.guess);
    start = StartFromPreviousMultipliers();
  }
  warmstart::OuterLoopSummary loop =
      loop_.Run(*this, *solver_, warm_start, RunStopping(start == MultiplierStart::kWarm), outer_);
  summary->num_stalled_projections += loop.stalled ? 1 : 0;
  if (start != MultiplierStart::kNoRecall && outer_.violation_tolerance > 0 &&
      !loop.reached_violation_tolerance) {
    // A start of lower merit is not always one the active-set Newton converges from (on
    // rod_on_rod 5 of 100 warm steps hit the cap where the cold start converged), nor is the
    // cold one: a step that misses the tolerance runs again from the other start, both runs
    // counted, and keeps the run that ends lower.
    SaveIterate(kFirstRunSlot);
    RestoreIterate(kColdSlot);
    if (start == MultiplierStart::kCold) {
      warmstart::ScopedTimer timer(&summary->seconds.guess);  // as the first start
      ApplyRecalledImpulses();
    }
    in_final_set_.clear();
    slipping_.clear();
    const warmstart::OuterLoopSummary second = loop_.Run(
        *this, *solver_, warm_start, RunStopping(start == MultiplierStart::kCold), outer_);
    summary->num_stalled_projections += second.stalled ? 1 : 0;
    ++summary->num_multiplier_warm_start_retries;
    if (second.reached_violation_tolerance || second.final_violation <= loop.final_violation) {
      loop = AfterAbandonedRun(loop, second);
    } else {
      RestoreIterate(kFirstRunSlot);
      loop = AfterAbandonedRun(second, loop);
    }
  }
  if (multiplier_warm_start_ == MultiplierWarmStart::kAll) {
    previous_joint_multipliers_ = state_->multipliers;
    if (step_predictor_ != nullptr && !coupled_contacts()) {
      step_predictor_->ObserveSolution(system_, rhs_, state_->multipliers);
    }
  }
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
  summary->num_best_iterate_endings =
      loop.final_iterate + 1 < static_cast<int>(loop.violations.size()) ? 1 : 0;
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
  double contact_violation = 0.0;
  if (coupled_contacts()) {
    contacts_->EvaluateCoupledRows(model_, state, &contact_rows_);
    contact_violation = CoupledRowsViolation(state);
  } else {
    contact_violation = ContactViolation(context_, state);
  }
  violation_ = std::max(violation, contact_violation);

  merit_ = std::sqrt(merit + contact_violation * contact_violation);
}

double LinearizedProjection::CoupledRowsViolation(const RodState& state) const {
  // The complementarity residual of the candidate rows, in the units of Violation (C / l):
  // - a normal row that pushes (lambda > 0) must satisfy its regularised equation, C + alpha_tilde
  //   lambda / h^2 = 0 with alpha_tilde / h^2 = kContactRegularization (J M^-1 J^T) (the joints'
  //   residual is C + alpha_tilde lambda as well): |C + eps w lambda|. Measuring |C| instead asked
  //   for what the system does not solve: a pile's bottom contact (lambda = 7.3e-3 N s, w = 93)
  //   rests 6.8e-7 m deep by design, 1.4e-5 > 1e-5 over its 5 cm segment, and its step could
  //   never converge. (w at this iterate; S holds the w of the linearisation that set the rows,
  //   which differs by the rotation since, a second-order amount of a 1e-6-relative term.) But
  //   no deeper than the row's depth_limit: the regularised equation is a solution only while
  //   its depth is small (four balanced rows at a pinched crossing rested 1.8 r deep in a step
  //   that converged), so the excess -C - depth_limit counts as well;
  // - a free normal row must not penetrate: max(0, -C);
  // - a sticking contact (pushing, not slipped in this step) must not have moved along the ground
  //   or the other rod: |C_t| of its friction rows.
  double violation = 0.0;
  for (const CoupledContactRow& row : contact_rows_) {
    if (row.tangent || !std::isfinite(row.value)) continue;
    double residual = -row.value;
    if (row.multiplier > 0) {
      const auto inverse_mass = [&](int s) {
        return InverseMassMatrix(model_.segments()[s], state.orientations[s]);
      };
      const Matrix6 inverse_mass_b = row.segment_b >= 0 ? inverse_mass(row.segment_b) : Matrix6();
      const double w = ContactRowInverseMass(row, inverse_mass(row.segment),
                                             row.segment_b >= 0 ? &inverse_mass_b : nullptr);
      residual = std::max(std::abs(row.value + kContactRegularization * w * row.multiplier),
                          -row.value - row.depth_limit);
    }
    violation = std::max(violation, residual * row.scale);
  }
  for (const CoupledContactRow& row : contact_rows_) {
    if (!row.tangent || row.friction <= 0) continue;
    const int n = row.normal_row;
    if (contact_rows_[n].multiplier <= 0 || !std::isfinite(contact_rows_[n].value)) continue;
    if (n < static_cast<int>(slipping_.size()) && slipping_[n]) continue;
    violation = std::max(violation, std::abs(row.value) * row.scale);
  }
  return violation;
}

void LinearizedProjection::Linearize(int outer_iteration) {
  context_.outer_iteration = outer_iteration;
  system_.set_context(context_);
  UpdateInverseMasses();
  UpdateJointJacobians();
  // The contact-space solve keeps S the joints' system (the contact rows are solved in
  // PrepareCorrection, SolveInContactSpace).
  if (coupled_contacts() && !contact_space()) LinearizeContacts();
  system_.Assemble(jacobians_a_, jacobians_b_, inverse_masses_, context_.time_step_in_seconds);
}

void LinearizedProjection::UpdateInverseMasses() {
  const RodState& state = *state_;
  for (int s = 0; s < model_.num_segments(); ++s) {
    inverse_masses_[s] = InverseMassMatrix(model_.segments()[s], state.orientations[s]);
  }
}

void LinearizedProjection::UpdateJointJacobians() {
  const RodState& state = *state_;
  Vector6 value;  // the joints' values come from Evaluate
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Joint& joint = model_.joints()[j];
    EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                  state.positions[joint.b], state.orientations[joint.b], &value,
                  &jacobians_a_[j], &jacobians_b_[j]);
  }
}

void LinearizedProjection::LinearizeContacts() {
  // The first guess of the sets at this iterate. Normal rows: in S when they penetrate, push, or
  // (the hysteresis) were in the last solve's final set and are not yet separated by more than
  // the margin; the others at lambda = 0. Friction rows: in S (sticking, C = 0) with their
  // normal row unless the contact slipped earlier in this step; otherwise at lambda = 0.
  // ApplyCorrection then solves the complementarity problem of the linearised rows exactly (a
  // primal-dual active-set loop), so this is only where that loop starts.
  const int num_rows = static_cast<int>(contact_rows_.size());
  if (static_cast<int>(in_final_set_.size()) != num_rows) in_final_set_.resize(num_rows, 0);
  if (static_cast<int>(slipping_.size()) != num_rows) slipping_.resize(num_rows, 0);
  row_state_.assign(num_rows, RowState::kAtLower);
  row_keys_.resize(num_rows);
  in_pattern_.resize(num_rows);
  for (int r = 0; r < num_rows; ++r) {
    row_keys_[r] = ContactRowKey(contact_rows_[r]);
    in_pattern_[r] = std::binary_search(pattern_keys_.begin(), pattern_keys_.end(), row_keys_[r]);
  }
  joint_rhs_ = rhs_.head(6 * model_.num_joints());
  friction_targets_.assign(num_rows, 0.0);
  for (int r = 0; r < num_rows; ++r) {
    const CoupledContactRow& row = contact_rows_[r];
    if (row.tangent || !std::isfinite(row.value)) continue;
    const double margin = HysteresisMargin(row);
    if (row.value < 0 || row.multiplier > 0 || (in_final_set_[r] && row.value <= margin)) {
      SetNormalRowState(r, RowState::kActive);
    }
  }
  // Kinetic friction of the contacts that slipped earlier in this step, from their lambda_n now.
  for (int r = 0; r < num_rows; ++r) {
    if (!contact_rows_[r].tangent && slipping_[r]) SetKineticFriction(r, contact_rows_[r].multiplier);
  }
  SetContactRows();
}

void LinearizedProjection::SetNormalRowState(int normal_row, RowState state) {
  // A normal row and its friction rows: these stick with it unless the contact slipped.
  row_state_[normal_row] = state;
  const bool sticks = state == RowState::kActive &&
                      contact_rows_[normal_row].friction > 0 && !slipping_[normal_row];
  for (int k = 1; k <= 2; ++k) {
    row_state_[normal_row + k] = sticks ? RowState::kActive : RowState::kAtLower;
    // Released: no friction either (a slipping contact's target is set by its caller).
    if (state == RowState::kAtLower) friction_targets_[normal_row + k] = 0.0;
  }
}

double LinearizedProjection::HysteresisMargin(const CoupledContactRow& row) const {
  // The violation tolerance in the row's units (Violation scales C by 1 / length).
  return outer_.violation_tolerance / row.scale;
}

double LinearizedProjection::RowInverseMass(const CoupledContactRow& row) const {
  return ContactRowInverseMass(row, inverse_masses_[row.segment],
                               row.segment_b >= 0 ? &inverse_masses_[row.segment_b] : nullptr);
}

void LinearizedProjection::AddJointImpulses(const warmstart::Vector& delta_lambda,
                                            std::vector<Vector6>* impulses) const {
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Joint& joint = model_.joints()[j];
    (*impulses)[joint.a].noalias() += jacobians_a_[j].transpose() * delta_lambda.segment<6>(6 * j);
    (*impulses)[joint.b].noalias() += jacobians_b_[j].transpose() * delta_lambda.segment<6>(6 * j);
  }
}

void LinearizedProjection::AddRowImpulse(const CoupledContactRow& row, double delta,
                                         std::vector<Vector6>* impulses) {
  (*impulses)[row.segment] += row.jacobian * delta;
  if (row.segment_b >= 0) (*impulses)[row.segment_b] += row.jacobian_b * delta;
}

void LinearizedProjection::SetContactRows() {
  const int num_joints = model_.num_joints();
  const int num_rows = static_cast<int>(contact_rows_.size());
  active_rows_.clear();
  for (int r = 0; r < num_rows; ++r) {
    if (row_state_[r] == RowState::kActive) active_rows_.push_back(r);
  }
  // The structure holds the rows of S at the last time a row joined S that was not in it
  // (pattern_keys_): the rows in S now and those that have left it since, so that its pattern,
  // and with it a direct solver's symbolic analysis, changes only when a row joins, not when
  // one leaves (most updates of the active-set loop release rows: a normal row that pulls, a
  // contact that starts to slip). A row of the structure out of S gets a zero Jacobian, b = 0
  // and the diagonal J M^-1 J^T it would have in S: its row and column of S are zero but for
  // that diagonal, so dlambda = 0 there and the rows in S solve exactly the system of the rows
  // in S alone (PrescribedDelta moves the rows out of S). Keeping more rows costs fill: every
  // candidate made the factor 23x larger (nnz(L) 1.27M against 55k over the pile's first 30
  // steps); the rows in S at any time in this step and the last, 4x (9x the factorisation
  // time over the first 80 steps); those of the last final set and every row that joined
  // since, 1.8x on average and 3.4x the factorisation time.
  bool joined = false;
  for (int r : active_rows_) joined = joined || !in_pattern_[r];
  if (joined) {
    pattern_keys_.clear();
    std::fill(in_pattern_.begin(), in_pattern_.end(), 0);
    for (int r : active_rows_) {
      pattern_keys_.push_back(row_keys_[r]);
      in_pattern_[r] = 1;
    }
    std::sort(pattern_keys_.begin(), pattern_keys_.end());
  }
  structure_keys_scratch_.clear();
  system_row_.assign(num_rows, -1);
  int num_structure = 0;
  for (int r = 0; r < num_rows; ++r) {
    if (!in_pattern_[r]) continue;
    structure_keys_scratch_.push_back(row_keys_[r]);
    system_row_[r] = 6 * num_joints + num_structure++;
  }
  if (structure_keys_scratch_ != structure_keys_) {
    // Rows joined the pattern or left the candidates: a new pattern (allocates; the chain
    // solver cannot take it).
    blocks_ = joint_blocks_;
    for (int r = 0; r < num_rows; ++r) {
      if (system_row_[r] < 0) continue;
      const CoupledContactRow& row = contact_rows_[r];
      ConstraintBlock block;
      block.size = 1;
      block.segment_a = row.segment;
      block.segment_b = row.segment_b;
      block.key = ConstraintKey::Unpack(row_keys_[r]);
      if (!row.tangent) block.lower[0] = 0.0;
      blocks_.push_back(block);
    }
    system_.SetStructure(blocks_, model_, system_.form());
    structure_keys_.swap(structure_keys_scratch_);
  }
  const double h = context_.time_step_in_seconds;
  const double inverse_h2 = 1.0 / (h * h);
  jacobians_a_.resize(num_joints + num_structure);
  jacobians_b_.resize(num_joints + num_structure);
  rhs_.conservativeResize(6 * num_joints + num_structure);
  // b = -C - alpha_tilde lambda of the rows in S, less what the rows out of it (with
  // dlambda = -lambda: a released contact gives its lambda back) already do to them:
  // b_i -= J_i M^-1 sum_f J_f^T dlambda_f.
  rhs_.head(6 * num_joints) = joint_rhs_;
  for (int r = 0; r < num_rows; ++r) {
    if (system_row_[r] < 0) continue;
    const CoupledContactRow& row = contact_rows_[r];
    const int block = num_joints + system_row_[r] - 6 * num_joints;
    Matrix6& jacobian_a = jacobians_a_[block];
    Matrix6& jacobian_b = jacobians_b_[block];
    jacobian_a.setZero();
    jacobian_b.setZero();
    const double w = RowInverseMass(row);
    Vector6 compliance = Vector6::Zero();
    if (row_state_[r] != RowState::kActive) {
      // Out of S: the diagonal alone (alpha_tilde = w, or 1 for a row on fixed segments).
      compliance[0] = (w > 0 ? w : 1.0) * h * h;
      system_.set_block_compliance(block, compliance);
      rhs_[system_row_[r]] = 0.0;
      continue;
    }
    jacobian_a.row(0) = row.jacobian.transpose();
    if (row.segment_b >= 0) jacobian_b.row(0) = row.jacobian_b.transpose();
    // A relative regularisation, alpha_tilde = kContactRegularization * (J M^-1 J^T)_ii: contact
    // rows are often dependent (a crossing touches two segments of each rod at their shared
    // joint, a segment lies on the ground at both ends next to its neighbour's), which makes S
    // singular with compliance 0. On normal rows it leaves C = -alpha_tilde lambda at
    // convergence: the regularisation times the displacement the contact's impulse causes.
    compliance[0] = kContactRegularization * w * h * h;
    system_.set_block_compliance(block, compliance);
    // The regularisation's -alpha_tilde lambda only on normal rows: it keeps the split of lambda
    // between dependent rows bounded (without it the helix on the ground diverged). A friction
    // row is solved for C_t = 0: its alpha_tilde only slows the outer iterations, it leaves no
    // bias (with -alpha_tilde lambda a sticking rod crept 2e-10 m per step whatever the
    // tolerance).
    rhs_[system_row_[r]] =
        row.tangent ? -row.value : -row.value - compliance[0] * inverse_h2 * row.multiplier;
  }
  for (Vector6& motion : prescribed_motion_) motion.setZero();
  bool any_prescribed = false;
  for (int r = 0; r < num_rows; ++r) {
    const double delta = PrescribedDelta(r);
    if (delta == 0) continue;
    AddRowImpulse(contact_rows_[r], delta, &prescribed_motion_);
    any_prescribed = true;
  }
  if (!any_prescribed) return;
  for (int s = 0; s < model_.num_segments(); ++s) {
    prescribed_motion_[s] = inverse_masses_[s] * prescribed_motion_[s];
  }
  for (int j = 0; j < num_joints; ++j) {
    const Joint& joint = model_.joints()[j];
    rhs_.segment<6>(6 * j).noalias() -= jacobians_a_[j] * prescribed_motion_[joint.a];
    rhs_.segment<6>(6 * j).noalias() -= jacobians_b_[j] * prescribed_motion_[joint.b];
  }
  for (int r : active_rows_) {
    const CoupledContactRow& row = contact_rows_[r];
    double change = row.jacobian.dot(prescribed_motion_[row.segment]);
    if (row.segment_b >= 0) change += row.jacobian_b.dot(prescribed_motion_[row.segment_b]);
    rhs_[system_row_[r]] -= change;
  }
}

double LinearizedProjection::PrescribedDelta(int row) const {
  // A row out of S is held at its target: lambda = 0 (a contact released during this step gives
  // its accumulated lambda back), or for the friction rows of a slipping contact the kinetic
  // friction of SetKineticFriction (friction_targets_).
  if (row_state_[row] == RowState::kActive) return 0.0;
  return friction_targets_[row] - contact_rows_[row].multiplier;
}

bool LinearizedProjection::SetKineticFriction(int normal_row, double normal_multiplier) {
  // Coulomb's kinetic friction at position level (Macklin et al. 2014, min(1, mu d_n / |d_t|)
  // of the slip removed): the tangential impulse that would stop this iterate's slip u
  // (lambda_t - u / w along t1, w = J M^-1 J^T of the row, t1 along u), projected onto the disc
  // of radius mu lambda_n. Continuous in u, so a slip that comes to rest keeps the impulse that
  // holds it instead of flipping t1 between outer iterations. Returns whether a target moved by
  // more than kFrictionTargetTolerance (relative).
  const CoupledContactRow& row = contact_rows_[normal_row];
  double targets[2] = {0.0, 0.0};
  if (row.friction > 0 && slipping_[normal_row] && row_state_[normal_row] == RowState::kActive) {
    const CoupledContactRow& t1 = contact_rows_[normal_row + 1];
    const CoupledContactRow& t2 = contact_rows_[normal_row + 2];
    const double w = RowInverseMass(t1);
    targets[0] = t1.multiplier - (w > 0 ? std::max(0.0, t1.value) / w : 0.0);
    targets[1] = t2.multiplier;
    const double limit = row.friction * std::max(0.0, normal_multiplier);
    const double length = std::hypot(targets[0], targets[1]);
    if (length > limit) {
      const double shrink = limit > 0 ? limit / length : 0.0;
      targets[0] *= shrink;
      targets[1] *= shrink;
    }
  }
  bool moved = false;
  for (int k = 0; k < 2; ++k) {
    double& target = friction_targets_[normal_row + 1 + k];
    if (std::abs(targets[k] - target) >
        kFrictionTargetTolerance * std::max(std::hypot(targets[0], targets[1]), 1e-300)) {
      moved = true;
    }
    target = targets[k];
  }
  return moved;
}

bool LinearizedProjection::UpdateActiveSet(const warmstart::Vector& delta_lambda,
                                           bool joins_allowed) {
  // One primal-dual active-set update of the rows from a solve, all rows at once: (0) below;
  // else (1) every normal row in S whose lambda + dlambda would pull (< 0) leaves S and goes to
  // its bound lambda = 0 (its accumulated lambda given back: prescribed dlambda = -lambda); else
  // (1b) the kinetic friction targets follow lambda_n; else, when `joins_allowed`, (2) every
  // normal row out of S that the correction would push into contact (linearised C below a small
  // fraction of the tolerance) joins S. Returns whether anything changed (then S is solved
  // again).
  const int num_rows = static_cast<int>(contact_rows_.size());
  double largest = 0;
  for (int r : active_rows_) {
    if (contact_rows_[r].tangent) continue;
    largest = std::max(largest,
                       std::abs(contact_rows_[r].multiplier + delta_lambda[system_row_[r]]));
  }
  // (0) Coulomb's cone: a sticking contact whose friction impulse would leave it,
  // |lambda_t| > mu lambda_n, slips for the rest of the step (its friction rows leave S and are
  // held at the kinetic friction target, SetKineticFriction). Slipping is never undone within a
  // step, so this cannot cycle.
  new_multipliers_.resize(num_rows);
  for (int r = 0; r < num_rows; ++r) new_multipliers_[r] = contact_rows_[r].multiplier;
  for (int r : active_rows_) new_multipliers_[r] += delta_lambda[system_row_[r]];
  bool changed = false;
  for (int r = 0; r < num_rows; ++r) {
    const CoupledContactRow& row = contact_rows_[r];
    if (row.tangent || row_state_[r] != RowState::kActive ||
        row_state_[r + 1] != RowState::kActive) {
      continue;
    }
    const Vector3 tangential = new_multipliers_[r + 1] * contact_rows_[r + 1].direction +
                               new_multipliers_[r + 2] * contact_rows_[r + 2].direction;
    if (tangential.norm() > row.friction * std::max(0.0, new_multipliers_[r]) * (1.0 + 1e-9)) {
      slipping_[r] = 1;
      SetNormalRowState(r, RowState::kActive);
      SetKineticFriction(r, new_multipliers_[r]);
      changed = true;
    }
  }
  if (changed) return true;
  // (1) Normal rows that would pull.
  for (int r : active_rows_) {
    if (contact_rows_[r].tangent) continue;
    if (new_multipliers_[r] < -1e-12 * largest) {
      SetNormalRowState(r, RowState::kAtLower);
      changed = true;
    }
  }
  if (changed) return true;  // the gaps below assume the rows in S stay
  // (1b) Kinetic friction follows the new lambda_n of its contact (a fixed point: re-solved
  // until the targets move by less than a relative 1e-6).
  for (int r = 0; r < num_rows; ++r) {
    if (contact_rows_[r].tangent || !slipping_[r]) continue;
    if (SetKineticFriction(r, new_multipliers_[r])) {
      changed = true;
      targets_changed_ = true;
    }
  }
  if (changed || !joins_allowed) return changed;
  // The correction's motion of each segment, dp = M^-1 J^T dlambda, for the linearised gaps of
  // the rows out of S.
  for (Vector6& correction : segment_corrections_) correction.setZero();
  for (int r : active_rows_) {
    AddRowImpulse(contact_rows_[r], delta_lambda[system_row_[r]], &segment_corrections_);
  }
  for (int r = 0; r < num_rows; ++r) {
    const double delta = PrescribedDelta(r);
    if (delta != 0) AddRowImpulse(contact_rows_[r], delta, &segment_corrections_);
  }
  AddJointImpulses(delta_lambda, &segment_corrections_);
  for (int r = 0; r < num_rows; ++r) {
    const CoupledContactRow& row = contact_rows_[r];
    if (row.tangent || row_state_[r] == RowState::kActive || !std::isfinite(row.value)) continue;
    // Fixed segments have a zero inverse mass: their part of the change vanishes.
    double gap = row.value + row.jacobian.dot(inverse_masses_[row.segment] *
                                              segment_corrections_[row.segment]);
    if (row.segment_b >= 0) {
      gap += row.jacobian_b.dot(inverse_masses_[row.segment_b] *
                                segment_corrections_[row.segment_b]);
    }
    if (gap < -0.01 * HysteresisMargin(row)) {
      SetNormalRowState(r, RowState::kActive);
      changed = true;
    }
  }
  return changed;
}

void LinearizedProjection::SolveContactComplementarity(warmstart::Vector* delta_lambda) {
  // Re-solve S dlambda = b with the updated sets until no normal row pulls, no free row
  // penetrates and every sticking contact is inside its cone (at the linearisation): the exact
  // solution of the linearised problem when the loop ends before its cap. Direct solvers make
  // each re-solve exact; iterative ones restart from the previous correction (restricted to the
  // rows still in S).
  const int num_joints = model_.num_joints();
  const int first = 6 * num_joints;
  seen_states_.clear();
  seen_states_.push_back(row_state_);
  bool joins_allowed = true;
  for (int update = 0; update < kMaxActiveSetUpdates; ++update) {
    const std::vector<int> previous = active_rows_;
    const std::vector<RowState> previous_state = row_state_;
    targets_changed_ = false;
    if (!UpdateActiveSet(*delta_lambda, joins_allowed)) break;
    // Sets seen before in this loop: the updates cycle (possible, S is not an M-matrix: the rod
    // couples rows with both signs). From then on no row joins S, so the sets only shrink (and
    // contacts only start to slip) and the loop ends, as a rule on a solution whose rows all
    // push (unless the shrinking comes back to a set seen before, below): a row left out that
    // penetrates joins at the next outer iteration's Linearize. (Keeping the
    // cycle's last solution instead, with its pulling rows clamped to lambda = 0, broke the
    // balance of dependent rows: on rod_pile that correction moved segments by up to 5 cm and
    // left the step unconverged. A kinetic friction update keeps the sets and is not a cycle.)
    if (!targets_changed_ &&
        std::find(seen_states_.begin(), seen_states_.end(), row_state_) != seen_states_.end()) {
      ++num_active_set_cycles_;
      // Without joins the sets only shrink, so they cannot cycle; they can still come back to a
      // set seen before the joins stopped, and the loop then stops on that set's solution.
      if (!joins_allowed) {
        row_state_ = previous_state;
        SetContactRows();
        break;
      }
      joins_allowed = false;
      row_state_ = previous_state;
      if (!UpdateActiveSet(*delta_lambda, joins_allowed)) break;
    }
    seen_states_.push_back(row_state_);
    previous_system_row_ = system_row_;  // the rows of *delta_lambda
    SetContactRows();
    // The guess: the joint part and the rows that stay in S (their place in the system moves
    // only when rows joined the structure); the others start at 0.
    guess_.setZero(rhs_.size());
    guess_.head(first) = delta_lambda->head(first);
    for (int r : active_rows_) {
      if (std::binary_search(previous.begin(), previous.end(), r)) {
        guess_[system_row_[r]] = (*delta_lambda)[previous_system_row_[r]];
      }
    }
    // What the correction is if this solve fails: the last one's, in this structure's rows.
    mapped_guess_ = guess_;
    // S depends only on the rows in it (their Jacobians are this linearisation's): when only
    // kinetic-friction targets moved, b changed and S did not (a direct solver then reuses its
    // factorisation).
    // The joints' blocks (the first num_joints) are this linearisation's and do not change in
    // the loop: only the contact rows' blocks and their couplings are filled again.
    if (active_rows_ != previous) {
      system_.ReassembleFrom(model_.num_joints(), jacobians_a_, jacobians_b_, inverse_masses_,
                             context_.time_step_in_seconds);
    }
    warmstart::StoppingCriteria criteria;
    criteria.max_num_iterations = 10 * static_cast<int>(rhs_.size()) + 100;
    criteria.relative_tolerance = 1e-10;
    criteria.absolute_tolerance =
        outer_.violation_tolerance > 0 ? 0.1 * InnerToleranceCap(outer_.violation_tolerance) : 0.0;
    const warmstart::SolveSummary solve = solver_->Solve(system_, rhs_, criteria, &guess_);
    ++num_active_set_solves_;
    if (solve.termination_type == warmstart::TerminationType::kInvalidInput ||
        !guess_.allFinite() || guess_.size() != rhs_.size()) {
      delta_lambda->swap(mapped_guess_);
      break;
    }
    *delta_lambda = guess_;
  }
}

// ---------------------------------------------------------------------------------------------
// ContactSolver::kContactSpace: the contact rows' complementarity problem in contact space.
//
// With the joints' rows j and the candidate contact rows c, S dlambda = b reads
//   S_jj dl_j + S_jc dl_c = b_j,   S_cj dl_j + S_cc dl_c (+ the rows' regularisation) ~ b_c,
// the contact rows complementary (normal: lambda + dl >= 0, the regularised gap g =
// (S dl - b)_n >= 0, one of them zero; friction: the accumulated impulse in the disc
// |lambda_t| <= mu lambda_n, g_t = 0 inside it). Eliminating dl_j = S_jj^-1 (b_j - S_jc dl_c)
// leaves the problem on W = S_cc - S_cj S_jj^-1 S_jc and b~ = b_c - S_cj S_jj^-1 b_j, solved by
// projected block Gauss-Seidel, one contact point (its normal row, then its two friction rows as
// a 2x2 block) at a time. The joints' factor is the outer loop's system (joints only in this
// mode) factorised once; a contact row's column of S_jc has non-zeros only at the joints of its
// one or two segments, and S_jj^-1 of it only over the run of joints (one rod) those belong to,
// so W couples two rows only when they touch a common rod, and forming it costs a few solves
// per row restricted to one rod.

void LinearizedProjection::SetJointRuns() {
  const int num_joints = model_.num_joints();
  const int num_segments = model_.num_segments();
  segment_joints_.assign(num_segments, {});
  for (int j = 0; j < num_joints; ++j) {
    segment_joints_[model_.joints()[j].a].push_back(j);
    segment_joints_[model_.joints()[j].b].push_back(j);
  }
  // Runs: maximal ranges of consecutive joints that each share a segment with the next. In a
  // model without junctions only consecutive joints couple (S_jj block tridiagonal), so the
  // upper block between two runs is zero and a solve restricted to one run is exact.
  run_first_.clear();
  segment_run_.assign(num_segments, -1);
  for (int j = 0; j < num_joints; ++j) {
    const Joint& joint = model_.joints()[j];
    bool continues = false;
    if (j > 0) {
      const Joint& previous = model_.joints()[j - 1];
      continues = joint.a == previous.a || joint.a == previous.b || joint.b == previous.a ||
                  joint.b == previous.b;
    }
    if (!continues) run_first_.push_back(j);
    const int run = static_cast<int>(run_first_.size()) - 1;
    segment_run_[joint.a] = run;
    segment_run_[joint.b] = run;
  }
  run_first_.push_back(num_joints);
}

bool LinearizedProjection::FormContactSpaceSystem(const warmstart::Vector& joint_solution) {
  warmstart::ScopedTimer timer(&summary_->contact_space_forming_seconds);
  const int num_rows = static_cast<int>(contact_rows_.size());
  const int num_runs = static_cast<int>(run_first_.size()) - 1;
  const auto& segments = model_.segments();
  // The rows solved (free) and those held at lambda = 0: a normal row without a direction and
  // the friction rows of a contact without friction or direction (as the active-set loop holds
  // them out of S).
  contact_space_free_.assign(num_rows, 0);
  contact_space_delta_.setZero(num_rows);
  for (int r = 0; r < num_rows; ++r) {
    const CoupledContactRow& row = contact_rows_[r];
    const CoupledContactRow& normal = contact_rows_[row.tangent ? row.normal_row : r];
    const bool valid = std::isfinite(normal.value);
    contact_space_free_[r] = valid && (!row.tangent || normal.friction > 0) ? 1 : 0;
    if (!contact_space_free_[r]) contact_space_delta_[r] = -row.multiplier;
  }
  // The rows that take part: free rows and held rows that give a multiplier back.
  auto takes_part = [&](int r) {
    return contact_space_free_[r] != 0 || contact_space_delta_[r] != 0;
  };
  contact_space_motion_a_.assign(num_rows, Vector6::Zero());
  contact_space_motion_b_.assign(num_rows, Vector6::Zero());
  segment_rows_.assign(model_.num_segments(), {});
  run_rows_.assign(num_runs, {});
  contact_space_columns_.assign(num_rows, {});
  for (int r = 0; r < num_rows; ++r) {
    if (!takes_part(r)) continue;
    const CoupledContactRow& row = contact_rows_[r];
    const int row_segments[2] = {row.segment, row.segment_b};
    for (int side = 0; side < 2; ++side) {
      const int s = row_segments[side];
      if (s < 0 || segments[s].fixed) continue;
      const Vector6& jacobian = side == 0 ? row.jacobian : row.jacobian_b;
      (side == 0 ? contact_space_motion_a_ : contact_space_motion_b_)[r] =
          inverse_masses_[s] * jacobian;
      segment_rows_[s].push_back(r);
      const int run = segment_run_[s];
      if (run < 0) continue;
      // The row's column of S_jc in this run: S_{j, r} = J_{j,s} M_s^-1 J_{r,s}^T per joint j on s.
      ContactSpaceColumn* column = ContactSpaceColumnIn(r, run);
      if (column == nullptr) {
        column = &contact_space_columns_[r].emplace_back();
        column->run = run;
        run_rows_[run].push_back(r);
      }
      const Vector6& motion = (side == 0 ? contact_space_motion_a_ : contact_space_motion_b_)[r];
      for (int j : segment_joints_[s]) {
        const Joint& joint = model_.joints()[j];
        const Vector6 entry =
            (joint.a == s ? jacobians_a_[j] : jacobians_b_[j]) * motion;
        const auto found = std::find(column->joints.begin(), column->joints.end(), j);
        if (found == column->joints.end()) {
          column->joints.push_back(j);
          column->entries.push_back(entry);
        } else {
          column->entries[found - column->joints.begin()] += entry;
        }
      }
    }
  }
  // Y = S_jj^-1 S_jc, one solve restricted to the run per (row, run).
  for (int r = 0; r < num_rows; ++r) {
    for (ContactSpaceColumn& column : contact_space_columns_[r]) {
      const int first = run_first_[column.run];
      const int end = run_first_[column.run + 1];
      column.solution.setZero(6 * (end - first));
      for (size_t k = 0; k < column.joints.size(); ++k) {
        column.solution.segment<6>(6 * (column.joints[k] - first)) += column.entries[k];
      }
      joint_factor_.SolveFactorizedRange(first, end, column.solution);
    }
  }
  // The rows of W (diagonal first) and b~.
  contact_space_matrix_.assign(num_rows, {});
  contact_space_rhs_.setZero(num_rows);
  contact_space_column_position_.assign(num_rows, -1);
  for (int r = 0; r < num_rows; ++r) {
    if (!takes_part(r)) continue;
    const CoupledContactRow& row = contact_rows_[r];
    std::vector<std::pair<int, double>>& entries = contact_space_matrix_[r];
    auto add = [&](int q, double value) {
      int& position = contact_space_column_position_[q];
      if (position < 0) {
        position = static_cast<int>(entries.size());
        entries.emplace_back(q, 0.0);
      }
      entries[position].second += value;
    };
    add(r, 0.0);
    // S_cc: rows sharing a movable segment.
    const int row_segments[2] = {row.segment, row.segment_b};
    for (int side = 0; side < 2; ++side) {
      const int s = row_segments[side];
      if (s < 0 || segments[s].fixed) continue;
      const Vector6& jacobian = side == 0 ? row.jacobian : row.jacobian_b;
      for (int q : segment_rows_[s]) {
        const CoupledContactRow& other = contact_rows_[q];
        add(q, jacobian.dot(other.segment == s ? contact_space_motion_a_[q]
                                               : contact_space_motion_b_[q]));
      }
    }
    // The regularisation alpha_tilde = kContactRegularization (J M^-1 J^T)_rr (SetContactRows).
    const double w = entries[0].second;
    entries[0].second += kContactRegularization * w;
    // - S_cj S_jj^-1 S_jc over the runs the row touches, and b~ = b - S_cj S_jj^-1 b_j.
    double rhs = row.tangent ? -row.value
                             : -row.value - kContactRegularization * w * row.multiplier;
    for (const ContactSpaceColumn& column : contact_space_columns_[r]) {
      const int first = run_first_[column.run];
      for (size_t k = 0; k < column.joints.size(); ++k) {
        rhs -= column.entries[k].dot(joint_solution.segment<6>(6 * column.joints[k]));
      }
      for (int q : run_rows_[column.run]) {
        const ContactSpaceColumn* other = ContactSpaceColumnIn(q, column.run);
        double product = 0.0;
        for (size_t k = 0; k < column.joints.size(); ++k) {
          product +=
              column.entries[k].dot(other->solution.segment<6>(6 * (column.joints[k] - first)));
        }
        add(q, -product);
      }
    }
    contact_space_rhs_[r] = rhs;
    for (const auto& entry : entries) contact_space_column_position_[entry.first] = -1;
    if (!std::isfinite(entries[0].second) || !std::isfinite(rhs)) return false;
  }
  return true;
}

double LinearizedProjection::ContactSpaceResidual() {
  // The natural map of the problem in the units of b, zero exactly at a solution (and at the
  // sweep's fixed point): per normal row W_rr (dl - max(-lambda, dl + g / W_rr)) with
  // g = b~ - W dl, per contact's friction rows W_tt (dl_t - (P(lambda_t + W_tt^-1 g_t) -
  // lambda_t)), P the projection onto the disc of radius mu (lambda_n + dl_n). Returned as the
  // largest row times its scale (1 / segment length): the units and the norm of the step's
  // violation, which it bounds to the linearisation's order. The 2-norm (the active-set loop's
  // ||r||_2 <= 0.1 InnerToleranceCap) asks sqrt(rows) more of it than the outer test needs, and
  // projected Gauss-Seidel cannot give that: on the pile's 2,160 rows its residual stalls at
  // 2e-7 m in the 2-norm after 30 sweeps (the split of lambda between dependent rows, which
  // the regularisation alone conditions, converges at 1e-5 per sweep), 10x above that cap,
  // while every row is within 1e-8 m.
  const int num_rows = static_cast<int>(contact_rows_.size());
  auto gap = [this](int r) { return ContactSpaceGap(r); };
  double largest = 0.0;
  for (int r = 0; r < num_rows; ++r) {
    const CoupledContactRow& row = contact_rows_[r];
    if (row.tangent || !contact_space_free_[r]) continue;
    const double diagonal = contact_space_matrix_[r][0].second;
    const double delta = contact_space_delta_[r];
    if (!(diagonal > 0)) continue;  // held at lambda = 0 by the sweep
    const double projected = std::max(-row.multiplier, delta + gap(r) / diagonal);
    const double residual = diagonal * (delta - projected);
    largest = std::max(largest, std::abs(residual) * row.scale);
    if (!contact_space_free_[r + 1]) continue;
    // The friction rows: W_tt (target - lambda_t) with the sweep's target, so that the residual
    // vanishes exactly at the sweep's fixed point (inside the disc: g_t = 0; on it: W_tt^-1 g_t
    // along lambda_t, outward).
    const int t1 = r + 1, t2 = r + 2;
    const FrictionBlock block = ContactSpaceFrictionBlock(r);
    const double w11 = block.w11, w12 = block.w12, w22 = block.w22;
    const double lambda1 = block.lambda1, lambda2 = block.lambda2;
    double target1 = lambda1, target2 = lambda2;
    ProjectFrictionImpulse(w11, w12, w22, gap(t1), gap(t2),
                           row.friction * std::max(0.0, row.multiplier + delta), &target1,
                           &target2);
    const double d1 = target1 - lambda1, d2 = target2 - lambda2;
    const double r1 = w11 * d1 + w12 * d2, r2 = w12 * d1 + w22 * d2;
    largest = std::max(largest, std::max(std::abs(r1), std::abs(r2)) * row.scale);
    if (!std::isfinite(r1 + r2 + residual)) return std::numeric_limits<double>::infinity();
  }
  return largest;
}

double LinearizedProjection::ContactSpaceGap(int r) const {
  double g = contact_space_rhs_[r];
  for (const auto& [q, value] : contact_space_matrix_[r]) g -= value * contact_space_delta_[q];
  return g;
}

LinearizedProjection::ContactSpaceColumn* LinearizedProjection::ContactSpaceColumnIn(int r,
                                                                                     int run) {
  for (ContactSpaceColumn& column : contact_space_columns_[r]) {
    if (column.run == run) return &column;
  }
  return nullptr;
}

LinearizedProjection::FrictionBlock LinearizedProjection::ContactSpaceFrictionBlock(
    int normal_row) const {
  const int t1 = normal_row + 1, t2 = normal_row + 2;
  FrictionBlock block;
  for (const auto& [q, value] : contact_space_matrix_[t1]) block.w12 = q == t2 ? value : block.w12;
  block.w11 = contact_space_matrix_[t1][0].second;
  block.w22 = contact_space_matrix_[t2][0].second;
  block.lambda1 = contact_rows_[t1].multiplier + contact_space_delta_[t1];
  block.lambda2 = contact_rows_[t2].multiplier + contact_space_delta_[t2];
  return block;
}

int LinearizedProjection::SweepContactSpace(double tolerance) {
  warmstart::ScopedTimer timer(&summary_->contact_space_sweep_seconds);
  const int num_rows = static_cast<int>(contact_rows_.size());
  auto gap = [this](int r) { return ContactSpaceGap(r); };
  for (int sweep = 1; sweep <= kMaxContactSpaceSweeps; ++sweep) {
    for (int r = 0; r < num_rows; ++r) {
      const CoupledContactRow& row = contact_rows_[r];
      if (row.tangent || !contact_space_free_[r]) continue;
      // The normal row: its Gauss-Seidel update, then lambda_n + dl_n >= 0.
      const double diagonal = contact_space_matrix_[r][0].second;
      if (!(diagonal > 0)) {
        contact_space_delta_[r] = -row.multiplier;
      } else {
        contact_space_delta_[r] =
            std::max(-row.multiplier, contact_space_delta_[r] + gap(r) / diagonal);
      }
      if (!contact_space_free_[r + 1]) continue;
      // The friction rows: their 2x2 block solved, the accumulated impulse projected onto the
      // disc of radius mu lambda_n (Coulomb's cone at position level, as the active-set loop's).
      const int t1 = r + 1, t2 = r + 2;
      const FrictionBlock block = ContactSpaceFrictionBlock(r);
      double lambda1 = block.lambda1, lambda2 = block.lambda2;
      ProjectFrictionImpulse(block.w11, block.w12, block.w22, gap(t1), gap(t2),
                             row.friction * std::max(0.0, row.multiplier + contact_space_delta_[r]),
                             &lambda1, &lambda2);
      contact_space_delta_[t1] = lambda1 - contact_rows_[t1].multiplier;
      contact_space_delta_[t2] = lambda2 - contact_rows_[t2].multiplier;
    }
    // The residual costs a sweep: it is checked every few sweeps and at the cap.
    if (sweep % kContactSpaceResidualInterval != 0 && sweep != kMaxContactSpaceSweeps) continue;
    const double residual = ContactSpaceResidual();
    if (!std::isfinite(residual)) return -sweep;
    if (residual <= tolerance) return sweep;
  }
  return -kMaxContactSpaceSweeps;
}

void LinearizedProjection::SolveInContactSpace(warmstart::Vector* correction) {
  const int first = 6 * model_.num_joints();
  const int num_rows = static_cast<int>(contact_rows_.size());
  prepared_.resize(first + num_rows);
  prepared_.head(first) = correction->head(first);
  slipping_.assign(num_rows, 0);
  bool solved = num_rows == 0;
  if (num_rows > 0) {
    if (static_cast<int>(segment_run_.size()) != model_.num_segments()) SetJointRuns();
    // S_jj's factor: the system is the joints' alone in this mode (Linearize), and only
    // consecutive joints couple in a model without junctions.
    bool factorized = true;
    {
      warmstart::ScopedTimer timer(&summary_->contact_space_forming_seconds);
      factorized = system_.IsBlockTridiagonal() &&
                   joint_factor_.Factorize(system_.diagonal_blocks(), system_.upper_blocks());
    }
    if (factorized && FormContactSpaceSystem(*correction)) {
      // The library's stopping rule on the projected residual, ||r|| <= max(rtol ||b~||, atol),
      // in the scaled max norm of the step's violation (ContactSpaceResidual): rtol 1e-10 and
      // atol a tenth of the half of the outer tolerance left to the linear solve, as the
      // active-set loop's solves (0.1 InnerToleranceCap, there in the 2-norm).
      double rhs_norm = 0.0;
      for (int r = 0; r < num_rows; ++r) {
        rhs_norm = std::max(rhs_norm, std::abs(contact_space_rhs_[r]) * contact_rows_[r].scale);
      }
      const double absolute =
          outer_.violation_tolerance > 0 ? 0.1 * 0.5 * outer_.violation_tolerance : 0.0;
      const double tolerance = std::max(1e-10 * rhs_norm, absolute);
      ++summary_->num_contact_space_solves;
      const int sweeps = ContactSpaceResidual() <= tolerance ? 0 : SweepContactSpace(tolerance);
      summary_->num_contact_space_sweeps += std::abs(sweeps);
      if (sweeps < 0) ++summary_->num_unconverged_contact_space_solves;
      solved = contact_space_delta_.allFinite();
    }
    if (solved) {
      // dl_j = S_jj^-1 b_j - sum_c Y_c dl_c, over the runs each row touches.
      for (int r = 0; r < num_rows; ++r) {
        const double delta = contact_space_delta_[r];
        prepared_[first + r] = delta;
        if (delta == 0) continue;
        for (const ContactSpaceColumn& column : contact_space_columns_[r]) {
          const int start = 6 * run_first_[column.run];
          prepared_.segment(start, column.solution.size()) -= delta * column.solution;
        }
      }
      // The contacts whose friction impulse ends on the disc slip in this iterate (their
      // friction rows then do not count as sticking in the step's violation).
      for (int r = 0; r < num_rows; ++r) {
        const CoupledContactRow& row = contact_rows_[r];
        if (row.tangent || !contact_space_free_[r] || !contact_space_free_[r + 1]) continue;
        const double radius = row.friction * (row.multiplier + prepared_[first + r]);
        const double length =
            std::hypot(contact_rows_[r + 1].multiplier + prepared_[first + r + 1],
                       contact_rows_[r + 2].multiplier + prepared_[first + r + 2]);
        slipping_[r] = length >= radius * (1.0 - 1e-9) ? 1 : 0;
      }
    } else {
      // No usable solve: the joints alone, every contact row held where it is.
      ++summary_->num_unconverged_contact_space_solves;
      for (int r = 0; r < num_rows; ++r) prepared_[first + r] = 0.0;
    }
  }
  LimitCorrection(&prepared_);
  correction->swap(prepared_);
  linearized_rows_ = contact_rows_;
}

double LinearizedProjection::InnerToleranceCap(double violation_tolerance) const {
  // |w_i r_i| <= max(w) ||r||_2: a linear residual below tol / (2 max w) leaves at most half the
  // tolerance to the linearisation, so a solve that stops there has done what the outer
  // tolerance needs and no more is wasted on it.
  return max_row_scale_ > 0 ? 0.5 * violation_tolerance / max_row_scale_
                            : std::numeric_limits<double>::infinity();
}

void LinearizedProjection::SaveIterate(int slot) {
  SavedIterate& saved = saved_[slot];
  saved.positions = state_->positions;
  saved.orientations = state_->orientations;
  saved.multipliers = state_->multipliers;
  if (coupled_contacts()) contacts_->SaveCoupledMultipliers(slot);
}

void LinearizedProjection::RestoreIterate(int slot) {
  const SavedIterate& saved = saved_[slot];
  state_->positions = saved.positions;
  state_->orientations = saved.orientations;
  state_->multipliers = saved.multipliers;
  if (coupled_contacts()) contacts_->RestoreCoupledMultipliers(slot);
}

void LinearizedProjection::PrepareCorrection(warmstart::Vector* correction) {
  if (!coupled_contacts()) return;
  if (contact_space()) {
    SolveInContactSpace(correction);
    return;
  }
  // The complementarity problem of the linearised contact rows, solved once per outer
  // iteration; the line search then scales its result, which stays feasible: lambda + s dlambda
  // >= 0 and inside the friction disc for s in [0, 1] when it holds at s = 0 and s = 1.
  const int first = 6 * model_.num_joints();
  const int num_rows = static_cast<int>(contact_rows_.size());
  if (num_rows > 0) {
    SolveContactComplementarity(correction);
    // Hysteresis: the final set is where the next outer iteration's set starts.
    std::fill(in_final_set_.begin(), in_final_set_.end(), 0);
    for (int r : active_rows_) in_final_set_[r] = contact_rows_[r].tangent ? 0 : 1;
  }
  // The prepared correction: the joints' dlambda, then one dlambda per candidate row (rows in
  // S: the solve's, a normal row clamped to lambda + dlambda >= 0, which only a loop stopped at
  // its cap can need; rows out of S: to their target, 0 or kinetic friction).
  prepared_.resize(first + num_rows);
  prepared_.head(first) = correction->head(first);
  for (int r = 0; r < num_rows; ++r) prepared_[first + r] = PrescribedDelta(r);
  for (int i = 0; i < static_cast<int>(active_rows_.size()); ++i) {
    const int r = active_rows_[i];
    const double delta = (*correction)[system_row_[r]];
    prepared_[first + r] =
        contact_rows_[r].tangent ? delta : std::max(delta, -contact_rows_[r].multiplier);
  }
  LimitCorrection(&prepared_);
  correction->swap(prepared_);
  // The rows of this linearisation: ApplyCorrection uses their Jacobians for every trial of the
  // line search (Evaluate replaces contact_rows_ at each trial).
  linearized_rows_ = contact_rows_;
}

void LinearizedProjection::LimitCorrection(warmstart::Vector* prepared) {
  const int first = 6 * model_.num_joints();
  for (Vector6& impulse : segment_corrections_) impulse.setZero();
  for (int r = 0; r < static_cast<int>(contact_rows_.size()); ++r) {
    if ((*prepared)[first + r] != 0) {
      AddRowImpulse(contact_rows_[r], (*prepared)[first + r], &segment_corrections_);
    }
  }
  AddJointImpulses(*prepared, &segment_corrections_);
  // The largest relative motion of a joint's two points, over what it may be: a fraction of the
  // shorter segment's length plus the joint's present gap (a correction that closes a gap moves
  // by it). A rigid motion of the rods, however large, is not limited: the linearisation gets
  // it exactly.
  const RodState& state = *state_;
  double largest = 0.0;
  auto motion = [&](int s) -> Vector6 {
    if (model_.segments()[s].fixed) return Vector6::Zero();
    return inverse_masses_[s] * segment_corrections_[s];
  };
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Joint& joint = model_.joints()[j];
    const Vector6 dp_a = motion(joint.a);
    const Vector6 dp_b = motion(joint.b);
    const Vector3 rho_a = state.orientations[joint.a] * joint.joint_point_a;
    const Vector3 rho_b = state.orientations[joint.b] * joint.joint_point_b;
    const Vector3 relative = (dp_a.head<3>() + dp_a.tail<3>().cross(rho_a)) -
                             (dp_b.head<3>() + dp_b.tail<3>().cross(rho_b));
    const double gap =
        ((state.positions[joint.a] + rho_a) - (state.positions[joint.b] + rho_b)).norm();
    const double allowed =
        kMaxJointMotionPerLength *
            std::min(model_.segments()[joint.a].length, model_.segments()[joint.b].length) +
        gap;
    largest = std::max(largest, relative.norm() / allowed);
  }
  if (largest > 1.0) {
    *prepared /= largest;
    ++summary_->num_limited_corrections;
  }
}

void LinearizedProjection::ApplyCorrection(const warmstart::Vector& correction) {
  // Coupled: `correction` is PrepareCorrection's (joints, then every candidate row).
  RodState* state = state_;
  const bool coupled = coupled_contacts();
  const int first = 6 * model_.num_joints();
  if (coupled) {
    state->multipliers += correction.head(first);
  } else {
    state->multipliers += correction;
  }
  for (Vector6& segment_correction : segment_corrections_) segment_correction.setZero();
  if (coupled) {
    for (int r = 0; r < static_cast<int>(linearized_rows_.size()); ++r) {
      const double delta = correction[first + r];
      if (delta == 0) continue;
      contacts_->AddToCoupledMultiplier(r, linearized_rows_[r], delta);
      AddRowImpulse(linearized_rows_[r], delta, &segment_corrections_);
    }
  }
  AddJointImpulses(correction, &segment_corrections_);
  MoveSegments(segment_corrections_);
}

void LinearizedProjection::MoveSegments(const std::vector<Vector6>& impulses) {
  RodState* state = state_;
  for (int s = 0; s < model_.num_segments(); ++s) {
    if (model_.segments()[s].fixed) continue;
    const Vector6 dp = inverse_masses_[s] * impulses[s];
    state->positions[s] += dp.head<3>();
    ApplyRotation(dp.tail<3>(), &state->orientations[s]);
  }
}

LinearizedProjection::MultiplierStart LinearizedProjection::StartFromPreviousMultipliers() {
  if (!RecallsMultipliers()) return MultiplierStart::kNoRecall;
  Evaluate(0);
  const double cold_merit = merit_;
  cold_rhs_norm_ = rhs_.norm();
  SaveIterate(kColdSlot);  // lambda = 0 everywhere, the handler's as well
  if (!ApplyRecalledImpulses()) return MultiplierStart::kNoRecall;
  // The safeguard: a start that the previous step's impulses make worse than the prediction
  // (the scene changed: a contact that separates, a state set from outside) is undone.
  Evaluate(0);
  if (merit_ <= cold_merit) {
    ++summary_->num_multiplier_warm_starts;
    return MultiplierStart::kWarm;
  }
  RestoreIterate(kColdSlot);
  ++summary_->num_rejected_multiplier_warm_starts;
  return MultiplierStart::kCold;
}

bool LinearizedProjection::RecallsJointMultipliers() const {
  return multiplier_warm_start_ == MultiplierWarmStart::kAll && state_->multipliers.size() > 0 &&
         previous_joint_multipliers_.size() == state_->multipliers.size();
}

bool LinearizedProjection::RecallsMultipliers() const {
  return RecallsJointMultipliers() || coupled_contacts();
}

bool LinearizedProjection::ApplyRecalledImpulses() {
  RodState* state = state_;
  const bool joints = RecallsJointMultipliers();
  // The contacts: x += M^-1 P with P the generalised impulses the recalled rows applied over the
  // previous step (sum J_k^T dlambda_k with each correction's own J), so that a settled scene
  // starts where it ended. Not J^T lambda at this prediction: dependent rows (the ground rows at
  // both ends of a segment and its joints, the pairs of a crossing) split lambda in directions
  // J^T barely sees, and at a slightly different J those splits turned the pile's segments by up
  // to 0.14 rad. Not J^T lambda at the previous step's last iterate either: in the pile's impact
  // phase that differed from the motion the step made by more than the motion itself (4e-3 m
  // against 3e-3).
  for (Vector6& segment_correction : segment_corrections_) segment_correction.setZero();
  const int recalled =
      coupled_contacts() ? contacts_->RecallCoupledMultipliers(&segment_corrections_) : 0;
  if (!joints && recalled == 0) return false;
  UpdateInverseMasses();  // M^-1 at the prediction (Linearize recomputes it at every iterate)
  if (joints) {
    // The joints: J^T lambda with J at this prediction, the impulse the recalled lambda applies
    // here. The step then ends where its corrections' sum of J^T dlambda says, as a cold step
    // does, so it solves the same equations of motion (x - x_pred = M^-1 J^T lambda to the
    // linearisation's order). The last step's applied impulses instead (in world axes, or turned
    // with their segments) left motion along the constraints that no correction takes back: a
    // net falling freely under gravity was 0.18 m from its cold-started trajectory after 20
    // steps, where the tolerance allows 3e-7 m, and a soft swinging rod gained energy.
    if (step_predictor_ != nullptr && !coupled_contacts()) {
      PredictStepMultipliers();
    } else {
      state->multipliers = previous_joint_multipliers_;
    }
    UpdateJointJacobians();
    AddJointImpulses(state->multipliers, &segment_corrections_);
  }
  MoveSegments(segment_corrections_);
  return true;
}

void LinearizedProjection::PredictStepMultipliers() {
  // The state is the prediction with lambda = 0 (the cold start), so Evaluate and Linearize give
  // the first outer iteration's b and S of a cold step: the system the network's data recorded.
  Evaluate(0);
  Linearize(0);
  step_predictor_->PredictGuess(system_, rhs_, &step_guess_);
  state_->multipliers = step_guess_.size() == state_->multipliers.size()
                            ? step_guess_
                            : previous_joint_multipliers_;
}

warmstart::InnerStopping& LinearizedProjection::RunStopping(bool warm) {
  if (!warm || !tolerance_from_cold_start_ || coupled_contacts()) return *stopping_;
  if (cold_reference_stopping_ == nullptr) {
    cold_reference_stopping_ =
        std::make_unique<ColdReferenceStopping>(stopping_.get(), &cold_rhs_norm_);
  }
  return *cold_reference_stopping_;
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
