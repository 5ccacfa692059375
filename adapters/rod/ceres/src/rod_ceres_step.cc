// The rod step as nonlinear least squares over Ceres; see the design note in rod/rod_ceres_step.h.
#include "rod/rod_ceres_step.h"

#include "warmstart/enum_names.h"

#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/sized_cost_function.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "rod/rod_kernels.h"
#include "warmstart/classical_warm_starts.h"

namespace rod {
namespace {

using Clock = std::chrono::steady_clock;
using RowMatrix34 = Eigen::Matrix<double, 3, 4, Eigen::RowMajor>;
using RowMatrix63 = Eigen::Matrix<double, 6, 3, Eigen::RowMajor>;
using RowMatrix64 = Eigen::Matrix<double, 6, 4, Eigen::RowMajor>;
using Matrix43 = Eigen::Matrix<double, 4, 3>;
constexpr int kParametersPerSegment = 7;  // x (3), q coeffs (x, y, z, w)

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

#define ROD_CERES_CHECK(condition, message)                                             \
  do {                                                                                  \
    if (!(condition)) {                                                                 \
      std::fprintf(stderr, "%s:%d: check failed: %s (%s)\n", __FILE__, __LINE__, #condition, \
                   message);                                                            \
      std::abort();                                                                     \
    }                                                                                   \
  } while (false)

/// G(q) in Eigen's coefficient order: column i = coeffs of 1/2 (0, e_i) (x) q, so that
/// q + G(q) dphi is the first-order rotation of q by the world rotation vector dphi.
Matrix43 QuaternionRateMatrix(const Quaternion& q) {
  Matrix43 g;
  for (int i = 0; i < 3; ++i) g.col(i) = PureTimes(0.5 * Vector3::Unit(i), q).coeffs();
  return g;
}

/// Maps a Jacobian with respect to the world rotation vector to the ambient quaternion (4
/// coefficients, Eigen order) of a possibly non-unit q: for t orthogonal to q (any tangent
/// direction of the manifold) the rotation vector of q + t is 4 G(q^)^T t / |q|, since the columns
/// of G(q^) are orthogonal with norm 1/2 and span the complement of q.
template <int Rows>
Eigen::Matrix<double, Rows, 4> AmbientJacobian(const Eigen::Matrix<double, Rows, 3>& d_dphi,
                                               const Quaternion& unit_q, double norm) {
  return (4.0 / norm) * d_dphi * QuaternionRateMatrix(unit_q).transpose();
}

Quaternion ReadQuaternion(const double* coeffs, double* norm) {
  Quaternion q{Eigen::Vector4d{Eigen::Map<const Eigen::Vector4d>(coeffs)}};
  *norm = q.norm();
  if (*norm > 0) q.coeffs() /= *norm;
  return q;
}

/// r = sqrt(m) (x - x*): the translational inertia of one free segment.
class PositionInertiaCost final : public ceres::SizedCostFunction<3, 3> {
 public:
  explicit PositionInertiaCost(const RodCeresStepper::Target* target) : target_(target) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Vector3> x(parameters[0]);
    Eigen::Map<Vector3>{residuals} = target_->sqrt_mass * (x - target_->position);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> j(jacobians[0]);
      j = target_->sqrt_mass * Matrix3::Identity();
    }
    return true;
  }

 private:
  const RodCeresStepper::Target* target_;
};

/// r = diag(sqrt(I)) R*^T 2 Im(q conj(q*)): the rotational inertia of one free segment, in the
/// body frame of q* (the hemisphere of d = q conj(q*) is chosen with w >= 0).
class RotationInertiaCost final : public ceres::SizedCostFunction<3, 4> {
 public:
  explicit RotationInertiaCost(const RodCeresStepper::Target* target) : target_(target) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    double norm = 0;
    const Quaternion q = ReadQuaternion(parameters[0], &norm);
    if (!(norm > 0) || !std::isfinite(norm)) return false;
    Quaternion d = q * target_->orientation.conjugate();
    if (d.w() < 0) d.coeffs() *= -1.0;
    const Matrix3& weight = target_->sqrt_inertia_times_rotation_transpose;
    Eigen::Map<Vector3>{residuals} = weight * (2.0 * d.vec());
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      // d(2 Im((1 + (0, dphi/2)) d)) / d dphi = w_d I - [v_d]x.
      const Matrix3 d_dphi = weight * (d.w() * Matrix3::Identity() - Skew(d.vec()));
      Eigen::Map<RowMatrix34>{jacobians[0]} = AmbientJacobian<3>(d_dphi, q, norm);
    }
    return true;
  }

 private:
  const RodCeresStepper::Target* target_;
};

/// r = alpha_tilde^-1/2 C(p) for one joint (rows 0-2 stretch, 3-5 bend-twist).
class JointCost final : public ceres::SizedCostFunction<6, 3, 4, 3, 4> {
 public:
  JointCost(const Joint* joint, const Vector6& sqrt_inverse_compliance)
      : joint_(joint), weight_(sqrt_inverse_compliance) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Vector3> x_a(parameters[0]);
    const Eigen::Map<const Vector3> x_b(parameters[2]);
    double norm_a = 0, norm_b = 0;
    const Quaternion q_a = ReadQuaternion(parameters[1], &norm_a);
    const Quaternion q_b = ReadQuaternion(parameters[3], &norm_b);
    if (!(norm_a > 0 && norm_b > 0) || !std::isfinite(norm_a) || !std::isfinite(norm_b)) {
      return false;
    }
    Vector6 value;
    Matrix6 jacobian_a, jacobian_b;
    const bool need_jacobians = jacobians != nullptr;
    EvaluateJoint(*joint_, x_a, q_a, x_b, q_b, &value, need_jacobians ? &jacobian_a : nullptr,
                  need_jacobians ? &jacobian_b : nullptr);
    Eigen::Map<Vector6>{residuals} = weight_.cwiseProduct(value);
    if (!need_jacobians) return true;
    jacobian_a = weight_.asDiagonal() * jacobian_a;
    jacobian_b = weight_.asDiagonal() * jacobian_b;
    if (jacobians[0] != nullptr) Eigen::Map<RowMatrix63>{jacobians[0]} = jacobian_a.leftCols<3>();
    if (jacobians[1] != nullptr) {
      Eigen::Map<RowMatrix64>{jacobians[1]} =
          AmbientJacobian<6>(jacobian_a.rightCols<3>(), q_a, norm_a);
    }
    if (jacobians[2] != nullptr) Eigen::Map<RowMatrix63>{jacobians[2]} = jacobian_b.leftCols<3>();
    if (jacobians[3] != nullptr) {
      Eigen::Map<RowMatrix64>{jacobians[3]} =
          AmbientJacobian<6>(jacobian_b.rightCols<3>(), q_b, norm_b);
    }
    return true;
  }

 private:
  const Joint* joint_;
  Vector6 weight_;
};

}  // namespace



bool RodCeresStepperOptions::IsValid(std::string* error) const {
  if (!(time_step_in_seconds > 0) || !std::isfinite(time_step_in_seconds)) {
    if (error != nullptr) {
      *error = "time_step = " + std::to_string(time_step_in_seconds) + " is out of range (> 0 s)";
    }
    return false;
  }
  std::string message;
  if (!solver.IsValid(&message)) {
    if (error != nullptr) *error = "solver: " + message;
    return false;
  }
  return true;
}

RodCeresStepper::RodCeresStepper(const RodModel& model, const RodCeresStepperOptions& options)
    : model_(model), options_(options) {}

RodCeresStepper::~RodCeresStepper() = default;

std::unique_ptr<RodCeresStepper> RodCeresStepper::Create(const RodModel& model,
                                                         const RodCeresStepperOptions& options,
                                                         std::string* error) {
  if (!options.IsValid(error)) return nullptr;
  std::unique_ptr<RodCeresStepper> stepper(new RodCeresStepper(model, options));
  const int num_segments = model.num_segments();
  const double h = options.time_step_in_seconds;
  stepper->parameters_ = warmstart::Vector::Zero(kParametersPerSegment * num_segments);
  stepper->targets_.assign(num_segments, Target{});
  stepper->last_correction_.assign(num_segments, Vector6::Zero());
  GatherExternalForces(model, &stepper->segment_forces_, &stepper->segment_torques_);
  switch (options.start) {
    case RodCeresStart::kPreviousSolution:
      stepper->warm_start_ = std::make_unique<warmstart::PreviousSolutionWarmStart>();
      break;
    case RodCeresStart::kExtrapolation:
      stepper->warm_start_ = std::make_unique<warmstart::ExtrapolationWarmStart>(1);
      break;
    default:
      break;
  }

  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // one shared instance
  stepper->manifold_ = std::make_unique<ceres::EigenQuaternionManifold>();
  stepper->problem_ = std::make_unique<ceres::Problem>(problem_options);
  ceres::Problem& problem = *stepper->problem_;
  double* data = stepper->parameters_.data();
  const RestPose& rest = model.rest_pose();
  stepper->Pack(rest.positions, rest.orientations);
  for (int s = 0; s < num_segments; ++s) {
    double* x = data + kParametersPerSegment * s;
    problem.AddParameterBlock(x, 3);
    problem.AddParameterBlock(x + 3, 4, stepper->manifold_.get());
    if (model.segments()[s].fixed) {
      problem.SetParameterBlockConstant(x);
      problem.SetParameterBlockConstant(x + 3);
      continue;
    }
    const Target* target = &stepper->targets_[s];
    problem.AddResidualBlock(new PositionInertiaCost(target), nullptr, x);
    problem.AddResidualBlock(new RotationInertiaCost(target), nullptr, x + 3);
  }
  for (const Joint& joint : model.joints()) {
    const Vector6 weight = (joint.compliance / (h * h)).cwiseInverse().cwiseSqrt();
    double* a = data + kParametersPerSegment * joint.a;
    double* b = data + kParametersPerSegment * joint.b;
    problem.AddResidualBlock(new JointCost(&joint, weight), nullptr, a, a + 3, b, b + 3);
  }
  return stepper;
}

void RodCeresStepper::set_predicted_correction(const std::vector<Vector6>& correction) {
  predicted_correction_.clear();
  if (correction.size() != static_cast<size_t>(model_.num_segments())) return;
  for (const Vector6& dp : correction) {
    if (!dp.allFinite()) return;
  }
  predicted_correction_ = correction;
}

void RodCeresStepper::Pack(const std::vector<Vector3>& x, const std::vector<Quaternion>& q) {
  for (int s = 0; s < model_.num_segments(); ++s) {
    parameters_.segment<3>(kParametersPerSegment * s) = x[s];
    parameters_.segment<4>(kParametersPerSegment * s + 3) = q[s].coeffs();
  }
}

void RodCeresStepper::ApplyCorrection(const std::vector<Vector6>& correction) {
  for (int s = 0; s < model_.num_segments(); ++s) {
    if (model_.segments()[s].fixed) continue;
    parameters_.segment<3>(kParametersPerSegment * s) += correction[s].head<3>();
    Quaternion q(Eigen::Vector4d(parameters_.segment<4>(kParametersPerSegment * s + 3)));
    ApplyRotation(correction[s].tail<3>(), &q);
    parameters_.segment<4>(kParametersPerSegment * s + 3) = q.coeffs();
  }
}

// The same stage as RodSimulator::Predict (rod_kernels.h).
void RodCeresStepper::Predict(RodState* state) {
  PredictSegments(model_, options_.time_step_in_seconds, segment_forces_, segment_torques_, state);
}

RodCeresStepSummary RodCeresStepper::StepCeres(RodState* state) {
  RodCeresStepSummary summary;
  const int num_segments = model_.num_segments();
  const size_t size = static_cast<size_t>(num_segments);
  ROD_CERES_CHECK(state != nullptr && state->positions.size() == size &&
                      state->orientations.size() == size && state->velocities.size() == size &&
                      state->angular_velocities.size() == size &&
                      state->multipliers.size() == model_.num_constraint_rows(),
                  "the state does not match the model; make it with MakeInitialState(model)");
  const double h = options_.time_step_in_seconds;
  Clock::time_point start = Clock::now();
  const RodState old_state = *state;
  Predict(state);
  for (int s = 0; s < num_segments; ++s) {
    Target& target = targets_[s];
    const Segment& segment = model_.segments()[s];
    target.position = state->positions[s];
    target.orientation = state->orientations[s];
    target.sqrt_mass = std::sqrt(segment.mass);
    target.sqrt_inertia_times_rotation_transpose =
        segment.inertia.cwiseSqrt().asDiagonal() * target.orientation.toRotationMatrix().transpose();
  }
  Pack(state->positions, state->orientations);
  summary.seconds.predict = SecondsSince(start);

  start = Clock::now();
  if (options_.start == RodCeresStart::kPredictedCorrection && correction_predictor_) {
    std::vector<Vector6> correction;
    if (correction_predictor_(model_, *state, &correction)) set_predicted_correction(correction);
  }
  bool corrected = false;
  if (options_.start == RodCeresStart::kPreviousCorrection && has_last_correction_) {
    ApplyCorrection(last_correction_);
    corrected = true;
  } else if (options_.start == RodCeresStart::kPredictedCorrection &&
             !predicted_correction_.empty()) {
    ApplyCorrection(predicted_correction_);
    corrected = true;
  }
  predicted_correction_.clear();
  summary.seconds.guess = SecondsSince(start);

  start = Clock::now();
  double guess_inside_solve = 0;  // the warm start's prediction, timed inside this window
  if (warm_start_ != nullptr) {
    summary.solve = warmstart::SolveNonlinearLeastSquaresWithWarmStart(options_.solver, *warm_start_,
                                                                       problem_.get(), &parameters_);
    guess_inside_solve = std::max(0.0, summary.solve.guess_time_in_seconds);
    summary.seconds.guess += guess_inside_solve;
  } else {
    summary.solve = warmstart::SolveNonlinearLeastSquares(options_.solver, problem_.get(), &parameters_);
    summary.solve.warm_start = RodCeresStartToString(options_.start);
    summary.solve.guess_status =
        corrected ? warmstart::GuessStatus::kAccepted : warmstart::GuessStatus::kNotUsed;
    summary.solve.guess_time_in_seconds = summary.seconds.guess;
  }
  summary.seconds.solve = std::max(0.0, SecondsSince(start) - guess_inside_solve);

  if (!summary.solve.IsSolutionUsable()) {
    *state = old_state;
    summary.finite = IsFinite(*state);
    return summary;
  }

  start = Clock::now();
  const double linear_factor = std::max(0.0, 1.0 - h * model_.effects().linear_damping);
  const double angular_factor = std::max(0.0, 1.0 - h * model_.effects().angular_damping);
  for (int s = 0; s < num_segments; ++s) {
    if (model_.segments()[s].fixed) {
      state->positions[s] = old_state.positions[s];
      state->orientations[s] = old_state.orientations[s];
      state->velocities[s].setZero();
      state->angular_velocities[s].setZero();
      last_correction_[s].setZero();
      continue;
    }
    const Vector3 x = parameters_.segment<3>(kParametersPerSegment * s);
    Quaternion q(Eigen::Vector4d(parameters_.segment<4>(kParametersPerSegment * s + 3)));
    q.normalize();
    q = AlignHemisphere(q, state->orientations[s]);
    // The correction p - p* relative to this step's prediction (the previous_correction start).
    last_correction_[s].head<3>() = x - targets_[s].position;
    Quaternion d = q * targets_[s].orientation.conjugate();
    if (d.w() < 0) d.coeffs() *= -1.0;
    last_correction_[s].tail<3>() = 2.0 * d.vec();
    state->positions[s] = x;
    state->orientations[s] = q;
    state->velocities[s] = linear_factor * (x - old_state.positions[s]) / h;
    Quaternion delta = q * old_state.orientations[s].conjugate();
    if (delta.w() < 0) delta.coeffs() *= -1.0;
    state->angular_velocities[s] = angular_factor * (2.0 / h) * delta.vec();
  }
  has_last_correction_ = true;
  state->time += h;
  summary.seconds.velocity = SecondsSince(start);

  // lambda = -alpha_tilde^-1 C(p): the XPBD multipliers of the minimiser.
  start = Clock::now();
  summary.max_stretch_violation = 0;
  summary.max_bend_twist_violation = 0;
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Joint& joint = model_.joints()[j];
    Vector6 value;
    EvaluateJoint(joint, state->positions[joint.a], state->orientations[joint.a],
                  state->positions[joint.b], state->orientations[joint.b], &value, nullptr, nullptr);
    state->multipliers.segment<6>(6 * j) = -(h * h) * value.cwiseQuotient(joint.compliance);
    summary.max_stretch_violation =
        std::max(summary.max_stretch_violation, value.head<3>().lpNorm<Eigen::Infinity>());
    summary.max_bend_twist_violation =
        std::max(summary.max_bend_twist_violation, value.tail<3>().lpNorm<Eigen::Infinity>());
  }
  summary.finite = IsFinite(*state);
  summary.seconds.measure = SecondsSince(start);
  return summary;
}

StepSummary RodCeresStepper::Step(RodState* state) {
  const RodCeresStepSummary ceres = StepCeres(state);
  StepSummary summary;
  summary.num_outer_iterations = 1;
  summary.num_inner_iterations = std::max(0, ceres.solve.num_iterations);
  summary.inner_iterations_per_outer = {summary.num_inner_iterations};
  if (!ceres.solve.IsConverged()) ++summary.num_unconverged_solves;
  if (!ceres.solve.IsSolutionUsable()) ++summary.num_failed_solves;
  summary.max_stretch_violation = ceres.max_stretch_violation;
  summary.max_constraint_violation = ceres.max_stretch_violation;
  summary.finite = ceres.finite;
  summary.seconds = ceres.seconds;
  return summary;
}

std::string RodCeresStepper::SolverName() const {
  return std::string("ceres(") +
         warmstart::TrustRegionStrategyToString(options_.solver.trust_region) + "," +
         warmstart::NonlinearLinearSolverToString(options_.solver.linear_solver) + ")";
}

std::string RodCeresStepper::WarmStartName() const {
  return RodCeresStartToString(options_.start);
}

}  // namespace rod
