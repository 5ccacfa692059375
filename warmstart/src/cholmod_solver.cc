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
  FactorizationStatistics statistics;
  // The values of the matrix `factor` holds (empty when it holds none or reuse is off).
  std::vector<double> factored_values;
  Vector solution_vector, residual, correction;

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

  bool Factorize(cholmod_sparse* view, std::string* error);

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

CholmodSolver::CholmodSolver(const CholmodOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {}

CholmodSolver::~CholmodSolver() = default;

std::string CholmodSolver::Name() const {
  std::string factorization = "automatic";
  if (options_.factorization == CholmodFactorization::kSimplicial) factorization = "simplicial";
  if (options_.factorization == CholmodFactorization::kSupernodal) factorization = "supernodal";
  switch (options_.ordering) {
    case CholmodOrdering::kDefault: return "cholmod(" + factorization + ")";
    case CholmodOrdering::kMetis: return "cholmod(" + factorization + ", metis)";
    case CholmodOrdering::kNestedDissection: return "cholmod(" + factorization + ", nesdis)";
  }
  return "cholmod";
}

SolverRequirements CholmodSolver::requirements() const {
  SolverRequirements requirements;
  requirements.needs_matrix_entries = true;
  requirements.uses_initial_guess = false;
  return requirements;
}

const FactorizationStatistics* CholmodSolver::factorization() const {
  return &impl_->statistics;
}

std::size_t CholmodSolver::FactorizationBytes() const {
  const cholmod_factor* factor = impl_->factor;
  if (factor == nullptr) return 0;
  const std::size_t n = factor->n;
  std::size_t bytes = sizeof(int) * 2 * n;  // Perm, ColCount
  if (factor->is_super) {
    bytes += sizeof(double) * factor->xsize + sizeof(int) * factor->ssize +
             sizeof(int) * 3 * (factor->nsuper + 1);  // super, pi, px
  } else {
    // x and i per entry; p (n + 1), nz (n), next and prev (n + 2 each) per column.
    bytes += (sizeof(double) + sizeof(int)) * factor->nzmax + sizeof(int) * (4 * n + 5);
  }
  return bytes;
}

bool CholmodSolver::Impl::Factorize(cholmod_sparse* view, std::string* error) {
  // The numeric factorisation into `factor` (analysed for this pattern), checked for positive
  // definiteness; on failure the factor is dropped so the next call analyses afresh.
  const int n = static_cast<int>(view->nrow);
  factored_values.clear();  // whatever happens, the factor no longer holds them
  const internal::Stopwatch factorization_clock;
  cholmod_factorize(view, factor, &common);
  statistics.factorization_seconds += factorization_clock.ElapsedSeconds();
  ++statistics.num_numeric_factorizations;
  // A simplicial LDL' factorisation succeeds on indefinite matrices (D has negative entries);
  // an SPD solver must refuse them, so D is checked here (the first entry of each column of L).
  if (common.status >= CHOLMOD_OK && !factor->is_super && !factor->is_ll) {
    const int* column_start = static_cast<const int*>(factor->p);
    const double* values = static_cast<const double*>(factor->x);
    for (int j = 0; j < n; ++j) {
      if (!(values[column_start[j]] > 0.0)) {
        factor->minor = j;
        break;
      }
    }
  }
  if (common.status == CHOLMOD_NOT_POSDEF || factor->minor < static_cast<size_t>(n)) {
    std::ostringstream out;
    out << "matrix is not positive definite (CHOLMOD stopped at column " << factor->minor
        << " of " << n << "); x = 0";
    // Drop the failed factor so the next call analyses afresh.
    cholmod_free_factor(&factor, &common);
    pattern.Clear();
    *error = out.str();
    return false;
  }
  if (common.status < CHOLMOD_OK) {
    *error = "cholmod_factorize failed with status " + std::to_string(common.status);
    return false;
  }
  return true;
}

void CholmodSolver::DoSolve(const LinearOperator& op, const Vector& rhs, const StoppingCriteria&,
                            const Bounds*, Vector* x, SolveSummary* summary_out) {
  SolveSummary& summary = *summary_out;
  auto finish = [&](TerminationType type, std::string message, int iterations) {
    summary.SetTermination(type, std::move(message), iterations);
  };
  const SparseMatrix* matrix = op.sparse_matrix();  // present and compressed: checked by Solve
  const int n = static_cast<int>(matrix->rows());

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
  if (options_.ordering == CholmodOrdering::kDefault) {
    common.nmethods = 0;
  } else {
    common.nmethods = 1;
    common.method[0].ordering =
        options_.ordering == CholmodOrdering::kMetis ? CHOLMOD_METIS : CHOLMOD_NESDIS;
  }
  if (!options_.reuse_symbolic_analysis || impl_->factor == nullptr ||
      !impl_->pattern.Matches(*matrix)) {
    if (impl_->factor != nullptr) cholmod_free_factor(&impl_->factor, &common);
    impl_->factored_values.clear();
    const internal::Stopwatch analysis_clock;
    impl_->factor = cholmod_analyze(&view, &common);
    impl_->statistics.analysis_seconds += analysis_clock.ElapsedSeconds();
    if (impl_->factor == nullptr) {
      return finish(TerminationType::kNumericalFailure, "cholmod_analyze failed", 0);
    }
    impl_->pattern.Store(*matrix);
    ++impl_->statistics.num_symbolic_analyses;
    impl_->statistics.factor_nonzeros = common.lnz;
  }
  // The same pattern with bitwise the same values as the factor's (only the right-hand side
  // changed): the factor is still exact, and comparing nnz(A) values costs far less than
  // factorising.
  const double* values = matrix->valuePtr();
  const auto num_values = static_cast<std::size_t>(matrix->nonZeros());
  if (options_.reuse_factorization && impl_->factored_values.size() == num_values &&
      std::equal(values, values + num_values, impl_->factored_values.begin())) {
    ++impl_->statistics.num_reused_factorizations;
  } else {
    std::string error;
    if (!impl_->Factorize(&view, &error)) {
      return finish(TerminationType::kNumericalFailure, error, 0);
    }
    if (options_.reuse_factorization) impl_->factored_values.assign(values, values + num_values);
  }

  const auto solve = [this, n](const Vector& b, Vector* out) {
    out->resize(n);
    return impl_->SolveWithFactor(b, out->data());
  };
  internal::RefineAndFinish(op, rhs, kMaxRefinementSteps, solve, "cholmod_solve failed",
                            &impl_->solution_vector, &impl_->residual, &impl_->correction, x,
                            &summary);
}

}  // namespace warmstart
