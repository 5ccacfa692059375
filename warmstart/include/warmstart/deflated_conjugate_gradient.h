// Deflated preconditioned conjugate gradient with a recycled Krylov space: k approximate low
// eigenvectors of M^-1 A, harvested from earlier solves of a sequence A_k x = b_k, are deflated
// from every later solve (Saad, Yeung, Erhel and Guyomarc'h 2000, "A deflated version of the
// conjugate gradient algorithm").
//
// Design note. The space W (n x k) lives in the solver object and persists across solves. Each
// solve: (1) the safeguard checks W against the new operator: the right size, finite, A W finite,
// E = W'AW positive definite; directions that make E worse conditioned than max_condition_number
// are removed, and a space that fails is dropped (the summary says why) so the solve is plain
// PCG, never a failure or a wrong answer; (2) the Galerkin start x0 = x_-1 + W E^-1 W' r_-1 from
// whatever guess arrived (zero, projection, a learned guess), which minimises the A-norm error over
// x_-1 + span W; (3) PCG whose directions are made A-orthogonal to W,
// p = z + beta p - W E^-1 (AW)' z, so the iteration works on the spectrum without the deflated
// modes; (4) the harvest: the first harvest_num_directions search directions P are kept, and W
// becomes the k lowest Ritz vectors of the pencil (A, M) over span[W, P], M-normalised (W'MW = I).
// The projected matrices come from CG's own scalars (the idea of eigCG): in deflated PCG
// Z'AZ = diag(W'AW, p_j'Ap_j) and Z'MZ follows from r_j'z_j, beta_j, the deflation coefficients
// and W'MW, so the harvest needs no extra operator applies and O(n) work only for W'MW and the
// new W (docs/warmstart.md derives it). (5) The refresh rule: a deflated solve that needs more iterations per
// decade of residual reduction than max_rate_ratio times the last plain solve drops the space,
// and the next solve harvests a fresh one. Cost per solve: k operator applies (A W), k dot
// products and k axpys per iteration, and the harvest (k applies of M, O(k^2 n + (k + l) k n)
// and two dense eigensolves of size k + l); all of it is inside the summary's time_in_seconds
// (recycled_space_seconds says how much).
//
// Why a solver and not a warm start: the deflated directions change every iteration and the
// harvest needs the search directions, neither of which a guess can do or see; and because the
// Galerkin start applies to the guess the solver receives, any warm start combines with it through
// SolveWithWarmStart unchanged. The space describes the operator's slow modes, not the solutions,
// so one space serves every outer iteration of a nonlinear solve (no per-iteration slots).
#pragma once

#include <memory>
#include <string>

#include "warmstart/linear_solver.h"
#include "warmstart/option_schema.h"
#include "warmstart/preconditioner.h"

namespace warmstart {

namespace internal {
struct ConjugateGradientWorkspace;
class RecycledSpace;
}  // namespace internal

/// The solver's configuration (keys of DeflatedConjugateGradientSchema() in brackets).
struct DeflatedConjugateGradientOptions {
  PreconditionerType preconditioner = PreconditionerType::kJacobi;  ///< ["preconditioner"]
  int block_size = 6;               ///< ["block_size"] for kBlockJacobi, [1, 1000].
  int recycled_dimension = 8;       ///< ["recycled_dimension"] k, directions kept, [1, 256].
  /// ["harvest_num_directions"] l, the first search directions of each solve that enter the
  /// Rayleigh-Ritz step with W, [1, 512]; n l doubles of memory.
  int harvest_num_directions = 64;
  /// ["max_condition_number"] of W'AW, > 1: directions beyond it count as dependent and are
  /// removed before the solve.
  double max_condition_number = 1e8;
  /// ["max_rate_ratio"] > 0: a deflated solve needing more than this times the iterations per
  /// decade of residual reduction of the last plain solve drops the space.
  double max_rate_ratio = 1.0;
  bool record_residual_history = false;  ///< ["record_residual_history"]
  /// DeflatedConjugateGradientSchema().Validate with no key prefix.
  bool IsValid(std::string* error) const;
};

/// The declared fields (keys above; block_size only for block_jacobi).
const OptionSchema<DeflatedConjugateGradientOptions>& DeflatedConjugateGradientSchema();
/// The recycled space's fields alone ("recycled_dimension", "harvest_num_directions",
/// "max_condition_number", "max_rate_ratio"; DeflatedConjugateGradientSchema includes them), for
/// callers that choose the preconditioner and its block size themselves, as the adapters' solver
/// options do with the preconditioner key they share with plain CG.
const OptionSchema<DeflatedConjugateGradientOptions>& RecycledSpaceSchema();

class DeflatedConjugateGradientSolver final : public LinearSolver {
 public:
  /// `options` must be valid (use CreateDeflatedConjugateGradientSolver to check them); a solve
  /// with invalid options reports kInvalidInput with the message.
  explicit DeflatedConjugateGradientSolver(const DeflatedConjugateGradientOptions& options = {});
  ~DeflatedConjugateGradientSolver() override;

  /// "deflated_conjugate_gradient(jacobi,8)", with the block size for block_jacobi
  /// ("deflated_conjugate_gradient(block_jacobi,6,8)").
  std::string Name() const override;
  /// SPD; the entries only with incomplete Cholesky; no bounds.
  SolverRequirements requirements() const override;

  const DeflatedConjugateGradientOptions& options() const { return options_; }

  /// Directions currently kept (0 before the first solve, after a drop or a reset).
  int recycled_dimension() const;
  /// The kept directions W (n x recycled_dimension()).
  const Matrix& recycled_space() const;
  /// Replaces the space, e.g. with modes known in advance; any content is accepted here and
  /// checked by the safeguard at the next solve (a wrong size, NaN or dependent directions are
  /// dropped there and reported).
  void SetRecycledSpace(const Matrix& directions);
  /// Forgets the space and the plain-iteration reference rate (a new problem).
  void ResetRecycledSpace();

 protected:
  void DoSolve(const LinearOperator& op, const Vector& rhs, const StoppingCriteria& criteria,
               const Bounds* bounds, Vector* x, SolveSummary* summary) override;

 private:
  DeflatedConjugateGradientOptions options_;
  std::unique_ptr<Preconditioner> preconditioner_;
  std::unique_ptr<internal::ConjugateGradientWorkspace> work_;
  std::unique_ptr<internal::RecycledSpace> space_;
};

/// Creates the solver; nullptr with `error` (the schema's message) for invalid options.
std::unique_ptr<DeflatedConjugateGradientSolver> CreateDeflatedConjugateGradientSolver(
    const DeflatedConjugateGradientOptions& options, std::string* error);

}  // namespace warmstart
