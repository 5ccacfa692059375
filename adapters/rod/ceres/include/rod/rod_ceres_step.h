// One time step of the Cosserat rod posed as nonlinear least squares and solved by Ceres:
// the variational form of the implicit step, warm-started by the same interface as the linear
// solvers. The only rod header that sees Ceres (target rod_ceres).
//
// Design note. The unknowns are the generalised coordinates p = (x_i, q_i) of all segments,
// packed into one vector of 7 numbers per segment: x (3) then q as Eigen stores it (x, y, z, w),
// each quaternion block on ceres::EigenQuaternionManifold; fixed segments are constant blocks.
// The step minimises
//   1/2 |x - x*|^2_M + 1/2 |rot(q, q*)|^2_I + 1/2 C(p)^T alpha_tilde^-1 C(p),  alpha_tilde = alpha/h^2,
// with p* the inertial prediction (the same Predict stage as the XPBD step). Residual blocks:
//   per free segment  r_x = sqrt(m) (x - x*)                                     (3 rows, m kg^1/2)
//                     r_q = diag(sqrt(I)) R*^T 2 Im(q conj(q*))  (hemisphere w >= 0; 3 rows)
//   per joint         r_c = alpha_tilde^-1/2 C(p)  (C and its Jacobians from EvaluateJoint)
// Its stationarity, M (p - p*) = J^T lambda with lambda = -alpha_tilde^-1 C, is the nonlinear XPBD
// system; XPBD solves it by linearising once per outer iteration, Ceres by Levenberg-Marquardt
// (or dogleg) on the full nonlinear cost, so both agree once converged, up to the inertia metric
// (XPBD uses the world inertia at the current iterate, this step the one at q*). Jacobians are
// analytic: the rotation-vector Jacobians of the kernels mapped to the ambient quaternion by
// 4 dC/dphi G(q)^T / |q|, valid for any tangent direction of the manifold. After the solve:
// v = (x - x_old) / h, w = 2 Im(q conj(q_old)) / h, damping, and lambda = -alpha_tilde^-1 C(p).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rod/rod_model.h"
#include "rod/step_options.h"
#include "rod/rod_state.h"
#include "rod/stepper.h"
#include "warmstart/nonlinear_least_squares.h"
#include "warmstart/warm_start.h"

namespace ceres {
class Problem;
class Manifold;
}  // namespace ceres

namespace rod {

struct RodCeresStepperOptions {
  double time_step_in_seconds = 0.02;  ///< h > 0, s.
  warmstart::NonlinearLeastSquaresOptions solver;
  RodCeresStart start = RodCeresStart::kInertialPrediction;
  bool IsValid(std::string* error) const;
};

struct RodCeresStepSummary {
  warmstart::NonlinearSolveSummary solve;  ///< Iterations, costs, termination, Ceres's report.
  double max_stretch_violation = -1;       ///< m, max |C_stretch| at the end of the step.
  double max_bend_twist_violation = -1;    ///< 1/m, max |Omega - Omega_0| at the end.
  bool finite = true;                      ///< Every number of the new state is finite.
  /// predict, guess (forming the start), solve (Ceres), velocity, measure.
  StageSeconds seconds;
};

class RodCeresStepper final : public Stepper {
 public:
  /// Builds the Ceres problem once for `model` (which must outlive the stepper). nullptr with
  /// `error` naming the option if the options are invalid.
  static std::unique_ptr<RodCeresStepper> Create(const RodModel& model,
                                                 const RodCeresStepperOptions& options,
                                                 std::string* error);
  ~RodCeresStepper() override;

  /// Advances `state` by one step (aborts if the state does not belong to the model). Never
  /// throws. If the solve gives no usable solution (NaN in the state or the residuals, invalid
  /// input), the state is left as it was and the summary says why.
  RodCeresStepSummary StepCeres(RodState* state);
  /// StepCeres in the common summary: one outer iteration whose inner iterations are Ceres's;
  /// the violation is that of the zero-stretch rows (the bend-twist rows are elastic energy
  /// here, not a constraint with multipliers).
  StepSummary Step(RodState* state) override;
  std::string SolverName() const override;
  /// The start's name ("previous_correction", ...).
  std::string WarmStartName() const override;
  std::vector<std::string> EffectNames() const override { return model_.EffectNames(); }

  /// The hook for a predicted correction dp (6 per segment: dx in m, world rotation vector in
  /// rad) used by the next step when start == kPredictedCorrection, then forgotten. Wrong sizes
  /// or non-finite values are ignored (the step starts from p*).
  void set_predicted_correction(const std::vector<Vector6>& correction);
  /// The predicted_correction start driven by a predictor (e.g. the network's dp,
  /// RodCorrectionNetwork): called in every step with start == kPredictedCorrection on the
  /// inertial prediction p*; a false return or a bad correction starts from p*. Its time counts
  /// as the guess's.
  using CorrectionPredictor =
      std::function<bool(const RodModel&, const RodState& predicted, std::vector<Vector6>*)>;
  void set_correction_predictor(CorrectionPredictor predictor) {
    correction_predictor_ = std::move(predictor);
  }

  const RodModel& model() const override { return model_; }
  const RodCeresStepperOptions& options() const { return options_; }
  /// Number of parameters: 7 per segment.
  int num_parameters() const { return static_cast<int>(parameters_.size()); }

  /// Per-segment inertial targets read by the cost functions (public for the cost functions in
  /// the implementation file only; not part of the API).
  struct Target {
    Vector3 position = Vector3::Zero();
    Quaternion orientation = Quaternion::Identity();
    Matrix3 sqrt_inertia_times_rotation_transpose = Matrix3::Zero();
    double sqrt_mass = 0;
  };

 private:
  RodCeresStepper(const RodModel& model, const RodCeresStepperOptions& options);
  void Predict(RodState* state);
  void Pack(const std::vector<Vector3>& x, const std::vector<Quaternion>& q);
  void ApplyCorrection(const std::vector<Vector6>& correction);

  const RodModel& model_;
  RodCeresStepperOptions options_;
  warmstart::Vector parameters_;
  std::vector<Target> targets_;
  std::unique_ptr<ceres::Manifold> manifold_;
  std::unique_ptr<ceres::Problem> problem_;
  std::unique_ptr<warmstart::WarmStart> warm_start_;
  std::vector<Vector6> last_correction_, predicted_correction_;
  CorrectionPredictor correction_predictor_;
  bool has_last_correction_ = false;
  std::vector<Vector3> segment_forces_, segment_torques_;
};

}  // namespace rod
