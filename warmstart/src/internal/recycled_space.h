// The recycled Krylov space of DeflatedConjugateGradientSolver: k directions W kept across the
// solves of a sequence, checked against each new operator (the safeguard), used for the Galerkin
// start and the deflated directions, and refreshed after each solve by a Rayleigh-Ritz step over
// [W, the solve's first search directions] whose projected matrices come from CG's own scalars
// (see deflated_conjugate_gradient.h).
#pragma once

#include <Eigen/Cholesky>
#include <string>

#include "warmstart/linear_operator.h"
#include "warmstart/preconditioner.h"
#include "warmstart/types.h"

namespace warmstart::internal {

struct RecycledSpaceSettings {
  int max_dimension = 8;            ///< k, the directions kept.
  int num_harvested_directions = 64; ///< l, search directions recorded per solve.
  double max_condition_number = 1e8; ///< of W'AW; directions beyond it count as dependent.
  double max_rate_ratio = 1.0;      ///< drop when deflated iterations per decade exceed this x plain.
};

class RecycledSpace {
 public:
  void set_settings(const RecycledSpaceSettings& settings) { settings_ = settings; }

  /// Makes the space ready for a solve with `op`: checks the directions (size, finite), forms A W
  /// and E = W'AW, drops directions that make E singular or badly conditioned, and drops the
  /// whole space if it does not fit the operator or E is not positive definite. Returns the
  /// directions used (0: the plain iteration); `note` says what the safeguard did ("" if nothing).
  /// Also resets the recording of search directions for this solve.
  int Prepare(const LinearOperator& op, std::string* note);

  /// x += W E^-1 W' r; r -= A W E^-1 W' r (so that W' r = 0). Allocation-free.
  void CorrectIterate(Vector* x, Vector* r);
  /// p -= W E^-1 (AW)' z (p made A-orthogonal to W). Allocation-free.
  void DeflateDirection(const Vector& z, Vector* p);
  /// Keeps the search direction p_j = zhat_j + beta_j p_{j-1} (beta 0 on a restart) with
  /// rho_j = r_j' z_j, its curvature p_j' A p_j and the deflation coefficients of the last
  /// DeflateDirection, while fewer than num_harvested_directions were kept in this solve; stops at
  /// the first restart (the relations the harvest relies on hold within one Krylov sequence).
  void RecordDirection(const Vector& p, double beta, double rho, double curvature);

  /// After a solve whose iterate is usable: W <- the k smallest Ritz vectors of the pencil
  /// (A, M) over span[W, recorded directions], M-normalised (W'MW = I). Then applies
  /// the refresh rule: `iterations_per_decade` (< 0: not measurable) of a plain solve becomes the
  /// reference; a deflated solve slower than max_rate_ratio x the reference drops the space.
  /// Appends what happened to `note`.
  void Harvest(const Preconditioner& preconditioner, int num_used_directions,
               double iterations_per_decade, std::string* note);

  /// Replaces the directions (n x k', any content: Prepare checks them at the next solve).
  void SetDirections(const Matrix& directions);
  /// Forgets the directions and the reference rate.
  void Clear();
  int dimension() const { return static_cast<int>(directions_.cols()); }
  const Matrix& directions() const { return directions_; }
  double reference_iterations_per_decade() const { return reference_rate_; }

 private:
  void Drop(const std::string& why, std::string* note);

  RecycledSpaceSettings settings_;
  Matrix directions_;          // W, n x m
  Matrix applied_directions_;  // A W for the operator of the current solve
  Matrix energy_;              // E = W'AW
  Eigen::LLT<Matrix> gram_;    // its Cholesky factor
  Matrix recorded_;            // P, n x l (first num_recorded_ columns used)
  Matrix recorded_coefficients_;  // mu_j = E^-1 (AW)' z_j per recorded direction, m x l
  Vector betas_, rhos_, curvatures_;  // per recorded direction
  int num_recorded_ = 0;
  bool recording_ = true;
  Vector coefficients_;  // m-sized workspace
  // Harvest workspaces, kept so that a sequence of one size does not allocate them per solve.
  Matrix multiplied_, next_;  // M W; the next W
  Vector column_, product_;
  double reference_rate_ = -1;  // iterations per decade of the last plain solve
};

}  // namespace warmstart::internal
