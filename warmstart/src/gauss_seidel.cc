// Point and block Gauss-Seidel / SOR with forward or symmetric sweeps (see the header).
#include "warmstart/gauss_seidel.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "internal/solve_checks.h"

namespace warmstart {
namespace {

// A residual this many times larger than max(|r0|, |b|) means the sweeps diverge (possible for
// matrices that are neither SPD nor diagonally dominant); stop instead of producing inf.
constexpr double kDivergenceFactor = 1e8;

}  // namespace

bool GaussSeidelOptions::IsValid(std::string* error) const {
  std::ostringstream out;
  if (block_size < 1) {
    out << "block_size = " << block_size << " must be >= 1";
  } else if (!(relaxation > 0.0 && relaxation < 2.0)) {
    out << "relaxation = " << relaxation << " must be in (0, 2)";
  } else if (residual_check_interval < 1) {
    out << "residual_check_interval = " << residual_check_interval << " must be >= 1";
  } else {
    return true;
  }
  if (error != nullptr) *error = out.str();
  return false;
}

GaussSeidelSolver::GaussSeidelSolver(const GaussSeidelOptions& options) : options_(options) {}

std::string GaussSeidelSolver::Name() const {
  std::ostringstream out;
  out << (options_.relaxation == 1.0 ? "gauss_seidel(" : "sor(");
  out << (options_.block_size == 1 ? "point" : "block" + std::to_string(options_.block_size));
  out << "," << (options_.sweep == SweepType::kForward ? "forward" : "symmetric");
  if (options_.relaxation != 1.0) out << ",omega=" << options_.relaxation;
  out << ")";
  return out.str();
}

SolverRequirements GaussSeidelSolver::requirements() const {
  SolverRequirements requirements;
  requirements.needs_matrix_entries = true;
  requirements.needs_symmetric_positive_definite = false;
  requirements.honours_bounds = options_.block_size == 1;
  return requirements;
}

void GaussSeidelSolver::DoSolve(const LinearOperator& op, const Vector& rhs,
                                const StoppingCriteria& criteria, const Bounds* bounds, Vector* x,
                                SolveSummary* summary_out) {
  SolveSummary& summary = *summary_out;
  auto finish = [&](TerminationType type, std::string message, int iterations) {
    summary.SetTermination(type, std::move(message), iterations);
  };
  std::string error;
  if (!options_.IsValid(&error)) {
    return finish(TerminationType::kInvalidInput, "invalid options: " + error, -1);
  }
  const SparseMatrix* matrix = op.sparse_matrix();  // present: requirements() asks for it
  const int n = op.rows();
  const int block_size = std::min(options_.block_size, std::max(n, 1));
  const int num_blocks = n == 0 ? 0 : (n + block_size - 1) / block_size;
  // The inverse diagonal blocks, stored one after the other (row-major within a block) and
  // reused between solves, so a solve allocates nothing once the sizes repeat.
  inverse_values_.resize(static_cast<Eigen::Index>(num_blocks) * block_size * block_size);
  const bool symmetric = op.structure() == MatrixStructure::kSymmetricPositiveDefinite;
  for (int b = 0; b < num_blocks; ++b) {
    const int begin = b * block_size;
    const int size = std::min(block_size, n - begin);
    Eigen::Map<Matrix> block(inverse_values_.data() + static_cast<size_t>(b) * block_size *
                                                          block_size,
                             size, size);
    block.setZero();
    for (int row = begin; row < begin + size; ++row) {
      for (SparseMatrix::InnerIterator it(*matrix, row); it; ++it) {
        const int col = static_cast<int>(it.col());
        if (col >= begin && col < begin + size) block(row - begin, col - begin) = it.value();
      }
    }
    if (symmetric) {
      // LLT reads one triangle only, so it is used only when the operator is declared SPD.
      llt_.compute(block);
      if (llt_.info() != Eigen::Success) {
        return finish(TerminationType::kInvalidInput,
                      "diagonal block " + std::to_string(b) + " (rows " + std::to_string(begin) +
                          "..) is not positive definite",
                      -1);
      }
      block.setIdentity();
      llt_.solveInPlace(block);
    } else {
      lu_.compute(block);
      if (!lu_.isInvertible()) {
        return finish(TerminationType::kInvalidInput,
                      "diagonal block " + std::to_string(b) + " (rows " + std::to_string(begin) +
                          "..) is singular",
                      -1);
      }
      block = lu_.inverse();
    }
  }

  const double tolerance = summary.tolerance;
  // Projected Gauss-Seidel starts from the guess projected onto the box and measures the
  // projected residual.
  const bool has_lower = bounds != nullptr && bounds->lower.size() == n;
  const bool has_upper = bounds != nullptr && bounds->upper.size() == n;
  if (has_lower) *x = x->cwiseMax(bounds->lower);
  if (has_upper) *x = x->cwiseMin(bounds->upper);
  auto residual_of = [&](const Vector& iterate) {
    return bounds != nullptr ? ProjectedResidualNorm(op, rhs, *bounds, iterate, &residual_)
                             : internal::ResidualNorm(op, rhs, iterate, &residual_);
  };
  double residual_norm = residual_of(*x);
  summary.initial_residual_norm = residual_norm;
  if (options_.record_residual_history) summary.residual_history.assign(1, residual_norm);
  x_start_ = *x;
  const double divergence_limit =
      kDivergenceFactor * std::max(summary.initial_residual_norm, summary.rhs_norm);

  const double omega = options_.relaxation;
  const int* outer = matrix->outerIndexPtr();
  const int* inner = matrix->innerIndexPtr();
  const double* values = matrix->valuePtr();
  double local_buffer[64];
  Vector local_heap;
  if (block_size > 64) local_heap.resize(block_size);
  double* local = block_size > 64 ? local_heap.data() : local_buffer;
  double* xs = x->data();

  auto update_block = [&](int b) {
    const int begin = b * block_size;
    const int size = std::min(block_size, n - begin);
    const double* inverse =
        inverse_values_.data() + static_cast<size_t>(b) * block_size * block_size;
    for (int k = 0; k < size; ++k) {
      const int row = begin + k;
      double sum = rhs[row];
      for (int j = outer[row]; j < outer[row + 1]; ++j) sum -= values[j] * xs[inner[j]];
      local[k] = sum;
    }
    for (int k = 0; k < size; ++k) {
      double delta = 0.0;
      // Column-major storage of the size x size inverse.
      for (int l = 0; l < size; ++l) delta += inverse[k + l * size] * local[l];
      xs[begin + k] += omega * delta;
    }
    if (has_lower || has_upper) {  // block_size 1 (requirements): a projection per row
      if (has_lower) xs[begin] = std::max(xs[begin], bounds->lower[begin]);
      if (has_upper) xs[begin] = std::min(xs[begin], bounds->upper[begin]);
    }
  };

  int iteration = 0;
  while (true) {
    if (residual_norm <= tolerance) {
      summary.final_residual_norm = residual_norm;
      return finish(TerminationType::kConverged, "residual below tolerance", iteration);
    }
    if (!std::isfinite(residual_norm) || residual_norm > divergence_limit) {
      *x = x_start_;
      summary.final_residual_norm = summary.initial_residual_norm;
      std::ostringstream out;
      out << "sweeps diverge: |r| = " << residual_norm << " after " << iteration
          << " sweeps (the matrix is neither SPD nor diagonally dominant?); x reset to the guess";
      return finish(TerminationType::kNumericalFailure, out.str(), iteration);
    }
    if (iteration >= criteria.max_num_iterations) break;
    for (int b = 0; b < num_blocks; ++b) update_block(b);
    if (options_.sweep == SweepType::kSymmetric) {
      for (int b = num_blocks - 1; b >= 0; --b) update_block(b);
    }
    ++iteration;
    const bool check = iteration % options_.residual_check_interval == 0 ||
                       iteration == criteria.max_num_iterations;
    if (check || options_.record_residual_history) {
      residual_norm = residual_of(*x);
      if (options_.record_residual_history) summary.residual_history.push_back(residual_norm);
    }
  }
  summary.final_residual_norm = residual_norm;
  std::ostringstream out;
  out << "iteration budget of " << criteria.max_num_iterations << " sweeps exhausted, |r| = "
      << residual_norm << " > tolerance " << tolerance;
  finish(TerminationType::kMaxIterations, out.str(), iteration);
}

SolveSummary SolveGaussSeidel(const GaussSeidelOptions& options, const StoppingCriteria& criteria,
                              const LinearOperator& op, const Vector& rhs, Vector* x) {
  GaussSeidelSolver solver(options);
  return solver.Solve(op, rhs, criteria, x);
}

}  // namespace warmstart
