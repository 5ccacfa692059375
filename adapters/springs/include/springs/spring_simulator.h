// The implicit (backward Euler) step of a mass-spring system, solved by Newton iterations on the
// velocity through warmstart's generic outer loop: any linear solver, any inner stopping policy,
// one classical warm start per Newton iteration.
//
// Design note. Backward Euler advances (x_n, v_n) to
//   v = v_n + h M^-1 f(x_n + h v, v),   x_{n+1} = x_n + h v,
// with f = spring forces + M g - c M v (mass damping c). The step solves the momentum residual
//   r(v) = h f(x_n + h v, v) - M (v - v_n) = 0
// for the free particles' velocities by Newton from v^0 = v_n: outer iteration j linearises at
// v^j (x^j = x_n + h v^j), solves
//   ((1 + h c) M + h^2 K(x^j)) dv = r(v^j)
// (K the stiffness matrix, -df/dx, with every spring Hessian projected to be positive
// semidefinite: spring_kernels.h) and sets v^{j+1} = v^j + dv. This is the adapter's
// warmstart::LinearizedProblem; warmstart::OuterLoop runs it (outer_loop.h). The system is
// SpringSystem (spring_system.h): pinned particles are eliminated, one 3-block per free particle.
//
// Violation() is the outer convergence measure: max over free particles p of |r_p| / m_p, in m/s,
// the velocity error the Newton residual still leaves on the worst particle. It is a maximum and
// per unit mass, so it means the same for any particle count and any mass per particle: a 2-norm
// grows like sqrt(N) at equal accuracy, and |r_p| alone scales with m_p, which shrinks when a
// cloth is refined at fixed total mass. The loop stops once it is below
// solver.outer.violation_tolerance (m/s), or after solver.outer.max_num_outer_iterations Newton
// iterations. InnerToleranceCap caps the inner policy's absolute target at m_min tol / 2
// (kg m/s): a looser one lets a solve "converge" with a zero correction while the violation is
// still above tol, and Newton would stall there.
//
// Line search. The step is the minimiser of the incremental potential
//   Phi(v) = 1/2 |v - v_n|_M^2 + h c / 2 |v|_M^2 - h v' M g + E_springs(x_n + h v),
// whose gradient is -r(v) and whose (projected) Hessian is the system matrix, so dv is a descent
// direction of Phi. Far from the solution (stiff springs, large steps: k h^2 / m = 1e11) a full
// Newton step can overshoot so far that the step gains energy (measured: +600 J from rest on a
// 1e8 N/m cloth of 1 g particles at h = 1 s); with line_search on, ApplyCorrection backtracks
// (halving, Armijo constant 1e-4) until Phi decreases, which kept the energy at or below the
// start. It does not make Newton converge in fewer iterations there (on a stiff chain it needs
// more: docs/adding_an_adapter.md). Near the solution the full step passes the test and Newton
// keeps its quadratic rate.
//
// Energy. For convex spring energies (every spring stretched, or a motion along the springs) a
// backward Euler step never increases the mechanical energy: E_{n+1} + T_{n+1} <= E_n + T_n -
// 1/2 |v_{n+1} - v_n|_M^2 (convexity plus the step equation), with damping dissipating more.
//
// The step runs the stages of StageSeconds, each timed with warmstart::ScopedTimer (the Newton
// stages by the outer loop): predict (save x_n, v_n, pinned v = 0), assemble (residual, Hessians,
// in-place assembly), guess, solve (and the correction), update (x_{n+1} = x_n + h v), measure
// (the final violation and finiteness). It never throws: unconverged or failed solves are
// counted in the summary, and a non-finite state is reported (finite = false).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "springs/spring_model.h"
#include "springs/spring_state.h"
#include "springs/spring_system.h"
#include "warmstart/classical_warm_starts.h"
#include "warmstart/deflated_conjugate_gradient.h"
#include "warmstart/inner_stopping.h"
#include "warmstart/linear_solver.h"
#include "warmstart/outer_loop.h"
#include "warmstart/preconditioner.h"
#include "warmstart/warm_start.h"

namespace springs {

enum class SpringSolverType {
  kConjugateGradient,  ///< "cg": preconditioned CG (SpringSolverOptions::preconditioner).
  kGaussSeidel,        ///< "gauss_seidel": forward sweeps, point or 3x3 block.
  kCholmod,            ///< "cholmod": sparse Cholesky (the reference; ignores guesses).
  /// "deflated_cg": CG deflated by a recycled Krylov space (warmstart::
  /// DeflatedConjugateGradientSolver, SpringSolverOptions::deflated), kept for every Newton
  /// iteration and step of the simulator (SetOptions makes a new solver and a new space).
  kDeflatedConjugateGradient,
};
const char* SpringSolverTypeToString(SpringSolverType type);
/// Parses "cg", "gauss_seidel", "cholmod", "deflated_cg"; false if unknown (*type untouched).
bool ParseSpringSolverType(const std::string& name, SpringSolverType* type);

struct SpringSolverOptions {
  SpringSolverType type = SpringSolverType::kConjugateGradient;
  /// cg and deflated_cg; block_jacobi uses the particles' 3x3 blocks.
  warmstart::PreconditionerType preconditioner = warmstart::PreconditionerType::kBlockJacobi;
  /// deflated_cg only: the recycled space's fields (warmstart::RecycledSpaceSchema(), keys
  /// "solver.recycled_dimension", ...). Its preconditioner, block size and residual history are
  /// not read: CreateSpringSolver takes `preconditioner`, block size 3 and no history, as for cg.
  warmstart::DeflatedConjugateGradientOptions deflated;
  int gauss_seidel_block_size = 3;  ///< gauss_seidel only: 1 (point) or 3 (a particle's block).
  /// Backtrack each Newton correction until the incremental potential decreases (design note).
  bool line_search = true;
  /// Each Newton iteration's linear solve (policy, rtol, iteration budget).
  warmstart::InnerStoppingOptions inner = DefaultInner();
  /// Newton: at most max_num_outer_iterations, stopping once Violation() < violation_tolerance
  /// (m/s; 0 runs them all).
  warmstart::OuterLoopOptions outer = DefaultOuter();
  bool IsValid(std::string* error) const;

  /// per_step with rtol 1e-8; the later solves' absolute target 1e-8 ||r(v^0)|| is capped further
  /// by what the outer tolerance needs (design note).
  static warmstart::InnerStoppingOptions DefaultInner();
  /// K = 10 Newton iterations, 1e-6 m/s.
  static warmstart::OuterLoopOptions DefaultOuter();
};

struct SpringSimulatorOptions {
  double time_step_in_seconds = 0.01;  ///< h, s, > 0.
  SpringSolverOptions solver;
  /// The classical guess of every Newton iteration's solve, one history per iteration
  /// (warmstart::OuterIterationWarmStart with max_num_outer_iterations slots).
  warmstart::ClassicalWarmStartOptions warm_start;
  /// False with "<key>: value <v> is out of range (<range>)", for this adapter's own fields and
  /// for the library's option structs, whose schema keys are prefixed with where they sit (e.g.
  /// "solver.outer_iterations: value 0 is out of range ([1, 1000], an integer)").
  bool IsValid(std::string* error) const;
};

/// The backward Euler residual r(v) = h f(x_n + h v, v) - M (v - v_n) of a step of length h
/// from `start` (x_n, v_n) to end velocities `velocities` (3 per particle, pinned entries
/// ignored), kg m/s, 3 per free particle into *residual; returns its measure max_p |r_p| / m_p
/// (m/s), the simulator's Violation(). For checking a step against the equations it solves.
double BackwardEulerResidual(const SpringModel& model, double time_step_in_seconds,
                             const SpringState& start, const Eigen::VectorXd& velocities,
                             Eigen::VectorXd* residual);

/// The incremental potential Phi(v) of the design note, J, whose minimiser is the backward Euler
/// step from `start` to end velocities `velocities` (3 per particle, pinned entries ignored).
/// *scale (if given) receives the sum of the magnitudes of its terms, J: the size its rounding
/// is relative to.
double IncrementalPotential(const SpringModel& model, double time_step_in_seconds,
                            const SpringState& start, const Eigen::VectorXd& velocities,
                            double* scale = nullptr);

/// The linear solver of `options` (valid options; block sizes 3 where they apply).
std::unique_ptr<warmstart::LinearSolver> CreateSpringSolver(const SpringSolverOptions& options);

/// Seconds per stage of one step (see the design note).
struct StageSeconds {
  double predict = 0, assemble = 0, guess = 0, solve = 0, update = 0, measure = 0;
  double Total() const { return predict + assemble + guess + solve + update + measure; }
  void Add(const StageSeconds& other);
};

struct StepSummary {
  int num_outer_iterations = 0;  ///< Newton iterations (linear solves).
  int num_inner_iterations = 0;  ///< Summed over the solves.
  std::vector<int> inner_iterations_per_outer;
  std::vector<double> rhs_norms;  ///< ||r(v^j)||, kg m/s, of each solve.
  /// Violation() at v^0 .. v^{num_outer_iterations}, m/s: one entry per Newton iterate, the last
  /// is the final one (`violation`).
  std::vector<double> violations;
  int num_failed_solves = 0;      ///< Solves whose result was not usable (nothing applied).
  int num_unconverged_solves = 0;
  /// Halvings of the Newton correction by the line search, summed over the outer iterations.
  int num_line_search_halvings = 0;
  bool reached_violation_tolerance = false;  ///< Newton stopped on the outer tolerance.
  double violation = 0;  ///< m/s, max_p |r_p| / m_p at the end of the step.
  bool finite = true;    ///< The state after the step is finite.
  StageSeconds seconds;
};

class SpringSimulator final : private warmstart::LinearizedProblem {
 public:
  /// Keeps a reference to `model` (must outlive the simulator). nullptr with `error` naming the
  /// option if the options are invalid.
  static std::unique_ptr<SpringSimulator> Create(const SpringModel& model,
                                                 const SpringSimulatorOptions& options,
                                                 std::string* error);
  ~SpringSimulator() override;

  /// Advances `state` by one time step h. Never throws; numerical trouble is in the summary. The
  /// state must belong to the model (3 entries per particle; a programming error otherwise:
  /// aborts with a message).
  StepSummary Step(SpringState* state);

  /// Replaces the options (new solver, stopping policy and warm start, whose history starts
  /// empty). Invalid options: false with the field named in *error, and nothing changes.
  bool SetOptions(const SpringSimulatorOptions& options, std::string* error);
  const SpringSimulatorOptions& options() const { return options_; }
  const SpringModel& model() const { return model_; }
  /// E.g. "conjugate_gradient(block_jacobi,3)".
  std::string SolverName() const { return solver_->Name(); }
  /// The guess of the solves ("none" for solvers that ignore guesses).
  std::string WarmStartName() const;

  /// Replaces the per-Newton-iteration classical warm start by `warm_start` (not owned; e.g. a
  /// learned guess or a recorder); nullptr restores the classical one.
  void set_warm_start(warmstart::WarmStart* warm_start) { external_warm_start_ = warm_start; }
  /// The system of the last Newton iteration (its layout is valid from construction on).
  const SpringSystem& spring_system() const { return system_; }
  const warmstart::SolveSummary& last_solve_summary() const { return last_solve_; }

 private:
  SpringSimulator(const SpringModel& model, const SpringSimulatorOptions& options);
  // Builds solver, stopping and warm start for valid `options` (nullptr members on failure).
  bool MakeParts(const SpringSimulatorOptions& options,
                 std::unique_ptr<warmstart::LinearSolver>* solver,
                 std::unique_ptr<warmstart::InnerStopping>* stopping,
                 std::unique_ptr<warmstart::WarmStart>* warm_start, std::string* error) const;
  // r(v^j) into rhs_ and x^j into positions_ (from old_positions_, old_velocities_ and the
  // iterate velocities_); returns Violation().
  double ComputeResidual();
  // Phi at `velocities` from the step's start (positions_ is used as a workspace).
  double Potential(const Eigen::VectorXd& velocities, double* scale);

  // warmstart::LinearizedProblem
  void Evaluate(int iterate) override;
  void Linearize(int outer_iteration) override;
  double InnerToleranceCap(double violation_tolerance) const override;
  const warmstart::LinearOperator& system() const override { return system_; }
  const warmstart::Vector& rhs() const override { return rhs_; }
  double Violation() const override { return violation_; }
  void ApplyCorrection(const warmstart::Vector& correction) override;

  const SpringModel& model_;
  SpringSimulatorOptions options_;
  std::unique_ptr<warmstart::LinearSolver> solver_;
  std::unique_ptr<warmstart::InnerStopping> stopping_;
  std::unique_ptr<warmstart::WarmStart> warm_start_;
  warmstart::WarmStart* external_warm_start_ = nullptr;
  warmstart::OuterLoop loop_;
  SpringSystem system_;
  warmstart::SolveSummary last_solve_;
  // The step in progress: start state, iterate v^j (3 per particle), x^j, forces, Hessians.
  Eigen::VectorXd old_positions_, old_velocities_, velocities_, positions_, forces_;
  std::vector<Matrix3> hessians_;
  Eigen::VectorXd trial_velocities_;  // the line search's candidate
  warmstart::Vector rhs_;
  double violation_ = 0;
  StepSummary* summary_ = nullptr;
};

}  // namespace springs
