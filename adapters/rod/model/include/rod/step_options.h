// The options of a rod time step (how the constraints are projected, by which solver, from which
// guess) as plain data with their range checks: what scenes and command lines set, read by every
// stepper. The model layer owns them so that scene files can be parsed without the solvers.
#pragma once

#include <string>
#include <vector>

#include "warmstart/classical_warm_starts.h"
#include "warmstart/deflated_conjugate_gradient.h"
#include "warmstart/inner_stopping.h"
#include "warmstart/option_schema.h"
#include "warmstart/outer_loop.h"
#include "warmstart/preconditioner.h"

namespace rod {

/// How the operator applies itself and what it exposes to solvers.
enum class OperatorForm {
  kAssembled,   ///< CSR matrix (Eigen SpMV); exposes sparse_matrix(). Needed by Gauss-Seidel,
                ///< incomplete Cholesky and CHOLMOD.
  kBlocks,      ///< 6x6 block SpMV; also exposes sparse_matrix().
  kMatrixFree,  ///< y = J (M^-1 (J^T x)) + alpha_tilde x; exposes no matrix (only diagonals).
};
const char* OperatorFormToString(OperatorForm form);
bool ParseOperatorForm(const std::string& name, OperatorForm* form);
const std::vector<OperatorForm>& AllOperatorForms();

enum class ProjectionSolverType {
  kConjugateGradient,  ///< "cg"
  kGaussSeidel,        ///< "gauss_seidel" (block 6x6, forward sweeps)
  kCholmod,            ///< "cholmod" (simplicial)
  /// "direct": the exact solver of the structure: BlockTridiagonalSolver for chains,
  /// TreeLdltSolver for loop-free assemblies, warmstart::BlockCholeskySolver for loops
  /// (CreateProjectionSolver).
  kDirect,
  kXpbdGaussSeidel,    ///< "xpbd_gauss_seidel": per-joint nonlinear Gauss-Seidel, no S
  /// "ceres": the whole step as nonlinear least squares (RodCeresStepper, target rod_ceres);
  /// RodSimulator rejects it, CreateStepper builds the Ceres stepper instead.
  kCeres,
  /// "guess_only": no solve; the warm start's guess is applied as the correction (reported as
  /// unconverged, 0 iterations). Only for the paper's end-to-end comparison (Figure 7 b, rodsim
  /// evaluate --study stability), where a network replaces the solver; never a way to simulate,
  /// so scenes and --solver cannot select it (ParseProjectionSolverType does not accept it).
  kGuessOnly,
  /// "deflated_cg": deflated preconditioned CG with a recycled Krylov space
  /// (warmstart::DeflatedConjugateGradientSolver). One solver object serves the whole run, so
  /// the space harvested in one solve deflates the next, across outer iterations and steps; a
  /// system of another size (coupled contact rows joining or leaving) drops it.
  kDeflatedConjugateGradient,
  /// "block_cholesky": warmstart::BlockCholeskySolver on every system, whatever its structure
  /// (the exact solver `direct` picks for loops). With coupled contacts on chains it is the
  /// faster exact choice where contacts are many and sticking (3.9x CHOLMOD's factorisation on
  /// a resting pile of stiff rods) and the slower one where they are few or slide (2.3-4.4x on
  /// the shipped piles), so `direct` keeps CHOLMOD there (docs/contacts.md, "The block
  /// Cholesky for contact rows").
  kBlockCholesky,
};
const char* ProjectionSolverTypeToString(ProjectionSolverType type);
bool ParseProjectionSolverType(const std::string& name, ProjectionSolverType* type);
/// The types scenes and --solver accept, in documentation order.
const std::vector<ProjectionSolverType>& SelectableProjectionSolverTypes();

/// How the contact constraints of a step meet the joints (solver key "contact_projection").
enum class ContactProjection {
  /// "alternating": a separate contact pass after every outer iteration (ContactHandler::Project),
  /// alternating with the joint solve.
  kAlternating,
  /// "coupled": every active contact's normal row and two friction rows (ground and rod-rod) are
  /// rows of the projection system itself, solved with the joints in each outer iteration (an
  /// active-set loop keeps the accumulated lambda_n >= 0 and the friction in Coulomb's disc, or
  /// solver.contact_solver "contact_space"). Linear projection solvers only; `direct` then uses
  /// CHOLMOD for a chain's systems with contact rows and the block Cholesky for an assembly's.
  kCoupled,
};
const char* ContactProjectionToString(ContactProjection projection);
const std::vector<ContactProjection>& AllContactProjections();

/// Where a step's accumulated multipliers start (solver key "multiplier_warm_start"). XPBD starts
/// every step at lambda = 0; a warm start starts it at the previous step's final lambda of the
/// same constraint and moves the prediction by M^-1 P, P the impulse those rows applied over the
/// previous step (the sum of J^T dlambda of its corrections), so the first iterate is the one the
/// previous step's impulses would give (Box2D's and Bullet's warm-started impulses, at position
/// level). A start whose merit (the line search's residual norm) is above the cold start's is
/// undone (StepSummary::num_rejected_multiplier_warm_starts). Linear projection solvers only.
enum class MultiplierWarmStart {
  kNone,      ///< "none": lambda = 0, XPBD's start.
  /// "contacts": the coupled contact rows' lambda (normal and friction impulse), matched by contact
  /// (rod pair, or segment and end on the ground); needs contact_projection "coupled".
  kContacts,
  kAll,       ///< "all": the contacts' as above and every joint's lambda.
};
const char* MultiplierWarmStartToString(MultiplierWarmStart start);
const std::vector<MultiplierWarmStart>& AllMultiplierWarmStarts();

/// How a coupled step solves the complementarity problem of its contact rows in each outer
/// iteration (solver key "contact_solver"; docs/contacts.md, "A contact-space projected solver").
enum class ContactSolver {
  /// "active_set": a primal-dual active-set loop over S (joints and contact rows), every change
  /// of the set re-assembling and re-factorising S (the default).
  kActiveSet,
  /// "contact_space": the joints' part S_jj factorised once per outer iteration, the contact
  /// rows' Schur complement W = S_cc - S_cj S_jj^-1 S_jc formed from solves restricted to the
  /// rods a contact touches, projected block Gauss-Seidel on W (lambda_n >= 0, the friction disc
  /// on the accumulated multipliers), the joints recovered from S_jj. Needs type "direct",
  /// contact_projection "coupled" and a model without junctions (chains of rods).
  kContactSpace,
};
const char* ContactSolverToString(ContactSolver solver);
const std::vector<ContactSolver>& AllContactSolvers();

/// Where each Ceres solve of the "ceres" step starts (RodCeresStepper, rod_ceres_step.h).
enum class RodCeresStart {
  kInertialPrediction,  ///< "inertial": p* (the cold start).
  kPreviousSolution,    ///< "previous": the last step's solution (PreviousSolutionWarmStart).
  kExtrapolation,       ///< "extrapolation": 2 p_n - p_{n-1} (ExtrapolationWarmStart, order 1).
  kPreviousCorrection,  ///< "previous_correction": p* + the last step's correction p - p*.
  /// "predicted_correction": p* + the dp given by set_predicted_correction (e.g. a network);
  /// falls back to p* when none was given for this step.
  kPredictedCorrection,
};
const char* RodCeresStartToString(RodCeresStart start);
bool ParseRodCeresStart(const std::string& name, RodCeresStart* start);
const std::vector<RodCeresStart>& AllRodCeresStarts();

/// Type "ceres" only (scene object "solver": {"ceres": {...}} and key "start"): the nonlinear
/// solver's options by name, so that the rod library needs no Ceres headers; CreateStepper
/// converts them for RodCeresStepper (the names are warmstart_ceres's, checked by a rod_ceres
/// test).
struct RodCeresSolverOptions {
  RodCeresStart start = RodCeresStart::kPreviousCorrection;
  std::string trust_region = "levenberg_marquardt";
  std::string linear_solver = "sparse_normal_cholesky";
  int max_iterations = 50;            ///< >= 1.
  double function_tolerance = 1e-10;  ///< in (0, 1).
};
/// The names the scene accepts for RodCeresSolverOptions.
const std::vector<std::string>& RodCeresTrustRegionNames();
const std::vector<std::string>& RodCeresLinearSolverNames();

/// The rods' outer-loop defaults. A scaled tolerance of 1e-5 keeps every rod's length within
/// 1e-5 of its length under the elastic stretch of its stretch compliance at the end of a
/// converged step; in the grid of hard cases (E 1e4..1e10 Pa, N 2..2000, h 1e-4..0.05 s;
/// `rodsim sweep --table convergence`) the worst step needed 11 outer iterations, so a cap of 25
/// leaves room and still bounds the cost of a step that cannot converge (it is reported). The
/// line search damps a correction that makes the scaled residual grow past the largest of the
/// last 10 iterates' (non-monotone): the rods' iteration is not monotone in the residual, so the
/// monotone rule (memory 1) halved 15823 times on the soft rod at h = 0.5 s and cost 18% more
/// iterations, while memory 10 halved 4 times and cost none (docs/rod_simulator.md,
/// "Convergence of a step"). Steps with contacts skip it (LinearizedProjection).
constexpr double kDefaultConstraintTolerance = 1e-5;
constexpr int kMaxNumSubsteps = 1000;
constexpr int kDefaultMaxOuterIterations = 25;
constexpr int kDefaultLineSearchMemory = 10;
inline warmstart::OuterLoopOptions RodOuterLoopDefaults() {
  warmstart::OuterLoopOptions outer;
  outer.max_num_outer_iterations = kDefaultMaxOuterIterations;
  outer.violation_tolerance = kDefaultConstraintTolerance;
  outer.line_search = true;
  outer.line_search_memory = kDefaultLineSearchMemory;
  return outer;
}
/// The paper's Algorithm 1: exactly K outer iterations whatever the residual (violation
/// tolerance 0). Data generation and the learned-guess studies use it, so that every step has
/// the same number of systems to predict and the comparisons count the same work.
inline warmstart::OuterLoopOptions FixedOuterIterations(int k) {
  warmstart::OuterLoopOptions outer;
  outer.max_num_outer_iterations = k;
  outer.violation_tolerance = 0.0;
  outer.line_search = false;
  return outer;
}

/// How each step projects its constraints. The fields of a solver type are checked only when
/// that type is selected (IsValid).
struct ProjectionSolverOptions {
  ProjectionSolverType type = ProjectionSolverType::kConjugateGradient;
  /// cg and deflated_cg (block_jacobi: the joints' 6x6 blocks).
  warmstart::PreconditionerType preconditioner = warmstart::PreconditionerType::kJacobi;
  /// deflated_cg only: the recycled space's fields (keys of warmstart::RecycledSpaceSchema():
  /// "recycled_dimension", "harvest_num_directions", "max_condition_number", "max_rate_ratio").
  /// Its preconditioner, block size and residual history are not read: CreateProjectionSolver
  /// takes `preconditioner` above, block size 6 and no history, as for cg.
  warmstart::DeflatedConjugateGradientOptions deflated;
  /// Linear solvers only. kBlocks: the 6x6 block SpMV is 3.7x faster than CSR at N = 1000
  /// (bench/rod) and the CSR matrix is still there for solvers that need entries.
  OperatorForm operator_form = OperatorForm::kBlocks;
  /// Linear solvers only: alternating contact pass or contact rows inside S.
  ContactProjection contact_projection = ContactProjection::kAlternating;
  /// Linear solvers only: where each step's multipliers start (MultiplierWarmStart).
  MultiplierWarmStart multiplier_warm_start = MultiplierWarmStart::kNone;
  /// Coupled contacts only: how each outer iteration solves the contact rows (ContactSolver).
  ContactSolver contact_solver = ContactSolver::kActiveSet;
  /// The inner (linear) solves: stopping policy, rtol, iteration budget per solve.
  warmstart::InnerStoppingOptions inner;
  /// The outer loop: by default it runs until the scaled residual (ConstraintRowScales) is
  /// below kDefaultConstraintTolerance, at most kDefaultMaxOuterIterations times, with the
  /// non-monotone line search (RodOuterLoopDefaults). A fixed count K, as in the paper's
  /// Algorithm 1, is the explicit choice violation_tolerance = 0 (no line search then).
  warmstart::OuterLoopOptions outer = RodOuterLoopDefaults();
  /// ceres only.
  RodCeresSolverOptions ceres;
  /// The ranges of the selected type's fields (what needs a solver object is checked by
  /// CheckSimulatorOptions, rod_simulator.h).
  bool IsValid(std::string* error) const;
};

/// The keys of a scene's "solver" object: "type", "preconditioner" (cg, deflated_cg), the recycled
/// space's keys (deflated_cg: "recycled_dimension", ...), "operator" and
/// "contact_projection" (linear solvers), the inner stopping fields (linear solvers: "stopping", "relative_tolerance",
/// "max_iterations", the Eisenstat-Walker ones), the outer fields ("outer_iterations",
/// "constraint_tolerance"; not for ceres) and "start" (ceres); each checked only when it applies.
const warmstart::OptionSchema<ProjectionSolverOptions>& ProjectionSolverSchema();
/// The keys of "solver.ceres": "trust_region", "linear_solver", "max_iterations",
/// "function_tolerance".
const warmstart::OptionSchema<RodCeresSolverOptions>& RodCeresSolverSchema();

struct SimulatorOptions {
  double time_step_in_seconds = 0.02;  ///< h > 0.
  /// Each step of h runs as this many substeps of h / num_substeps (Macklin et al. 2019, "Small
  /// steps in physics simulation"), in [1, kMaxNumSubsteps]; scene key "substeps".
  int num_substeps = 1;
  /// Steps that do not converge are split (scene key "max_substeps"): a step that ends above
  /// solver.constraint_tolerance runs again from its start with 2, 4, 8, ... times num_substeps
  /// substeps, the last attempt with at most max_substeps, until one converges; the step keeps
  /// its last attempt (StepSummary::num_substeps, num_abandoned_attempts). 0, the default, never
  /// splits a step. Otherwise above num_substeps and at most kMaxNumSubsteps; needs a constraint
  /// tolerance (a fixed count of outer iterations never reports a step unconverged). Each
  /// attempt starts from the multipliers solver.multiplier_warm_start recalls at the step's start,
  /// not from an abandoned attempt's (RodSimulator::Step).
  int max_substeps = 0;
  ProjectionSolverOptions solver;
  warmstart::ClassicalWarmStartOptions warm_start;
  bool IsValid(std::string* error) const;
};

/// The step's own keys, "time_step" (s, > 0), "substeps" and "max_substeps".
const warmstart::OptionSchema<SimulatorOptions>& SimulatorStepSchema();

}  // namespace rod
