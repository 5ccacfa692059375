// Sparse Cholesky through the CHOLMOD C API, with the symbolic analysis kept while the pattern
// repeats and up to two steps of iterative refinement when the residual test fails.
#include "warmstart/cholmod_solver.h"

#include <cholmod.h>

#include <algorithm>
#include <sstream>
#include <vector>

#include "internal/solve_checks.h"

namespace warmstart {
namespace {

// Refinement steps tried when the first solve misses the residual test (ill-conditioning).
constexpr int kMaxRefinementSteps = 2;

}  // namespace

struct CholmodSolver::Impl {
  cholmod_common common;
  cholmod_factor* factor = nullptr;
  cholmod_dense* solution = nullptr;
  cholmod_dense* workspace_y = nullptr;
  cholmod_dense* workspace_e = nullptr;
  internal::SparsityPattern pattern;
  int num_symbolic_analyses = 0;
  int num_numeric_factorizations = 0;
  Vector residual, correction;

  Impl() {
    cholmod_start(&common);
    common.print = 0;  // Failures are reported in the summary, not on stderr.
  }
  ~Impl() {
    if (factor != nullptr) cholmod_free_factor(&factor, &common);
    if (solution != nullptr) cholmod_free_dense(&solution, &common);
    if (workspace_y != nullptr) cholmod_free_dense(&workspace_y, &common);
    if (workspace_e != nullptr) cholmod_free_dense(&workspace_e, &common);
    cholmod_finish(&common);
  }

  // Solves L L' y = rhs into `out` with the current factor.
  bool SolveWithFactor(const Vector& rhs, double* out) {
    cholmod_dense b{};
    b.nrow = rhs.size();
    b.ncol = 1;
    b.nzmax = rhs.size();
    b.d = rhs.size();
    b.x = const_cast<double*>(rhs.data());  // CHOLMOD reads B only.
    b.xtype = CHOLMOD_REAL;
    b.dtype = CHOLMOD_DOUBLE;
    if (!cholmod_solve2(CHOLMOD_A, factor, &b, nullptr, &solution, nullptr, &workspace_y,
                        &workspace_e, &common)) {
      return false;
    }
    std::copy_n(static_cast<const double*>(solution->x), rhs.size(), out);
    return true;
  }
};

bool CholmodOptions::IsValid(std::string* error) const {
  return internal::CheckStopping(0, relative_tolerance, absolute_tolerance, error);
}

CholmodSolver::CholmodSolver(const CholmodOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {}

CholmodSolver::~CholmodSolver() = default;

std::string CholmodSolver::Name() const {
  switch (options_.factorization) {
    case CholmodFactorization::kAutomatic: return "cholmod(automatic)";
    case CholmodFactorization::kSimplicial: return "cholmod(simplicial)";
    case CholmodFactorization::kSupernodal: return "cholmod(supernodal)";
  }
  return "cholmod";
}

StoppingCriteria CholmodSolver::stopping_criteria() const {
  return {kMaxRefinementSteps, options_.relative_tolerance, options_.absolute_tolerance};
}

void CholmodSolver::SetStoppingCriteria(const StoppingCriteria& criteria) {
  options_.relative_tolerance = criteria.relative_tolerance;
  options_.absolute_tolerance = criteria.absolute_tolerance;
}

int CholmodSolver::num_symbolic_analyses() const { return impl_->num_symbolic_analyses; }
int CholmodSolver::num_numeric_factorizations() const {
  return impl_->num_numeric_factorizations;
}

SolveSummary CholmodSolver::Solve(const LinearOperator& op, const Vector& rhs, Vector* x) {
  internal::SolveRecord record(Name());
  SolveSummary& summary = record.summary();
  std::string error;
  if (!options_.IsValid(&error)) return record.Reject("invalid options: " + error);
  const SparseMatrix* given = op.sparse_matrix();
  if (given == nullptr) {
    return record.Reject("CHOLMOD needs an assembled matrix; the operator is matrix-free");
  }
  if (op.structure() != MatrixStructure::kSymmetricPositiveDefinite) {
    return record.Reject("CHOLMOD (Cholesky) needs a symmetric positive definite matrix");
  }
  if (!internal::CheckSolveInputs(op, rhs, x, /*uses_guess=*/false, &summary)) return summary;
  const SparseMatrix* matrix = given;  // compressed: checked above

  const int n = static_cast<int>(matrix->rows());
  summary.rhs_norm = rhs.norm();
  summary.tolerance = stopping_criteria().Threshold(summary.rhs_norm);
  if (n == 0) {
    x->resize(0);
    summary.final_residual_norm = 0.0;
    return record.Finish(TerminationType::kConverged, "empty system", 0);
  }

  // Row-major storage of a symmetric matrix read as column-major is the same matrix; CHOLMOD uses
  // its lower triangle (stype = -1).
  cholmod_sparse view{};
  view.nrow = n;
  view.ncol = n;
  view.nzmax = matrix->nonZeros();
  view.p = const_cast<int*>(matrix->outerIndexPtr());
  view.i = const_cast<int*>(matrix->innerIndexPtr());
  view.x = const_cast<double*>(matrix->valuePtr());
  view.stype = -1;
  view.itype = CHOLMOD_INT;
  view.xtype = CHOLMOD_REAL;
  view.dtype = CHOLMOD_DOUBLE;
  view.sorted = 1;
  view.packed = 1;

  cholmod_common& common = impl_->common;
  common.supernodal = options_.factorization == CholmodFactorization::kSimplicial ? CHOLMOD_SIMPLICIAL
                      : options_.factorization == CholmodFactorization::kSupernodal
                          ? CHOLMOD_SUPERNODAL
                          : CHOLMOD_AUTO;
  if (!options_.reuse_symbolic_analysis || impl_->factor == nullptr ||
      !impl_->pattern.Matches(*matrix)) {
    if (impl_->factor != nullptr) cholmod_free_factor(&impl_->factor, &common);
    impl_->factor = cholmod_analyze(&view, &common);
    if (impl_->factor == nullptr) {
      return record.Finish(TerminationType::kNumericalFailure, "cholmod_analyze failed", 0);
    }
    impl_->pattern.Store(*matrix);
    ++impl_->num_symbolic_analyses;
  }
  cholmod_factorize(&view, impl_->factor, &common);
  ++impl_->num_numeric_factorizations;
  // A simplicial LDL' factorisation succeeds on indefinite matrices (D has negative entries);
  // an SPD solver must refuse them, so D is checked here (the first entry of each column of L).
  if (common.status >= CHOLMOD_OK && !impl_->factor->is_super && !impl_->factor->is_ll) {
    const int* column_start = static_cast<const int*>(impl_->factor->p);
    const double* values = static_cast<const double*>(impl_->factor->x);
    for (int j = 0; j < n; ++j) {
      if (!(values[column_start[j]] > 0.0)) {
        impl_->factor->minor = j;
        break;
      }
    }
  }
  if (common.status == CHOLMOD_NOT_POSDEF || impl_->factor->minor < static_cast<size_t>(n)) {
    std::ostringstream out;
    out << "matrix is not positive definite (CHOLMOD stopped at column " << impl_->factor->minor
        << " of " << n << "); x untouched";
    // Drop the failed factor so the next call analyses afresh.
    cholmod_free_factor(&impl_->factor, &common);
    impl_->pattern.Clear();
    return record.Finish(TerminationType::kNumericalFailure, out.str(), 0);
  }
  if (common.status < CHOLMOD_OK) {
    return record.Finish(TerminationType::kNumericalFailure,
                  "cholmod_factorize failed with status " + std::to_string(common.status), 0);
  }

  Vector solution(n);
  if (!impl_->SolveWithFactor(rhs, solution.data())) {
    return record.Finish(TerminationType::kNumericalFailure, "cholmod_solve failed", 0);
  }
  if (x->size() > 0 && x->size() == n && x->allFinite()) {
    summary.initial_residual_norm = internal::ResidualNorm(op, rhs, *x, &impl_->residual);
  }
  double residual_norm = internal::ResidualNorm(op, rhs, solution, &impl_->residual);
  int refinements = 0;
  impl_->correction.resize(n);
  while (residual_norm > summary.tolerance && refinements < kMaxRefinementSteps &&
         std::isfinite(residual_norm)) {
    if (!impl_->SolveWithFactor(impl_->residual, impl_->correction.data())) break;
    solution += impl_->correction;
    residual_norm = internal::ResidualNorm(op, rhs, solution, &impl_->residual);
    ++refinements;
  }
  summary.final_residual_norm = residual_norm;
  if (!solution.allFinite() || !std::isfinite(residual_norm)) {
    return record.Finish(TerminationType::kNumericalFailure, "solution is not finite; x untouched",
                  refinements);
  }
  *x = solution;
  if (residual_norm > summary.tolerance) {
    std::ostringstream out;
    out << "residual " << residual_norm << " exceeds tolerance " << summary.tolerance << " after "
        << refinements << " refinement steps (ill-conditioned matrix)";
    return record.Finish(TerminationType::kNumericalFailure, out.str(), refinements);
  }
  return record.Finish(TerminationType::kConverged,
                refinements == 0 ? "direct solve" : "direct solve with iterative refinement",
                refinements);
}

}  // namespace warmstart
