// The example of docs/integrating.md: adding a warmstart guess to solvers you already have (an
// Eigen ConjugateGradient loop and a hand-written Gauss-Seidel), and writing your own warm start.
// It exits non-zero if the warm-started solves do not beat the cold ones, so ctest checks the doc.
#include <Eigen/IterativeLinearSolvers>
#include <cstdio>

#include "warmstart/classical_warm_starts.h"
#include "warmstart/test_problems.h"
#include "warmstart/warm_start.h"

using warmstart::Vector;

// --- 1. Your own warm start: derive from WarmStart and implement two hooks. -------------------
// This one blends the previous solution with the extrapolated one; the base class checks size and
// finiteness of whatever DoPredictGuess writes, so a bug here costs iterations, never correctness.
class BlendedWarmStart final : public warmstart::WarmStart {
 public:
  std::string Name() const override { return "blended"; }

 protected:
  void DoPredictGuess(const warmstart::LinearOperator&, const Vector&, Vector* guess) override {
    if (newest_.size() != guess->size()) return;  // no history: keep the zero guess
    *guess = older_.size() == newest_.size() ? 1.5 * newest_ - 0.5 * older_ : newest_;
  }
  void DoObserveSolution(const warmstart::LinearOperator&, const Vector&,
                         const Vector& solution) override {
    older_ = newest_;
    newest_ = solution;
  }
  void DoReset() override { newest_.resize(0), older_.resize(0); }

 private:
  Vector newest_, older_;
};

// --- 2. A hand-written Gauss-Seidel, as it might exist in your code. ---------------------------
int HandWrittenGaussSeidel(const warmstart::SparseMatrix& a, const Vector& b, Vector* x,
                           double tolerance, int max_sweeps) {
  for (int sweep = 0; sweep < max_sweeps; ++sweep) {
    if ((b - a * *x).norm() <= tolerance * b.norm()) return sweep;
    for (int i = 0; i < a.rows(); ++i) {
      double sum = b[i], diagonal = 0;
      for (warmstart::SparseMatrix::InnerIterator it(a, i); it; ++it) {
        if (it.col() == i) diagonal = it.value();
        else sum -= it.value() * (*x)[it.col()];
      }
      (*x)[i] = sum / diagonal;
    }
  }
  return max_sweeps;
}

int main() {
  const warmstart::testing::ChainSystemSequence sequence({.num_joints = 30});
  constexpr int kNumSystems = 30;
  warmstart::SparseMatrix matrix;
  Vector rhs;

  // Eigen's ConjugateGradient: only the three marked lines are new.
  warmstart::ProjectionWarmStart warm_start(4);                       // (new)
  Eigen::ConjugateGradient<warmstart::SparseMatrix, Eigen::Lower | Eigen::Upper> cg;
  cg.setTolerance(1e-8);
  int cold_iterations = 0, warm_iterations = 0;
  for (int k = 0; k < kNumSystems; ++k) {
    sequence.System(k, &matrix, &rhs);
    cg.compute(matrix);
    const Vector cold = cg.solve(rhs);  // Eigen's solve is lazy: assign it, or nothing runs
    cold_iterations += static_cast<int>(cg.iterations());
    warmstart::SparseMatrixOperator op(matrix);                       // (new)
    Vector guess;
    warm_start.PredictGuess(op, rhs, &guess);                         // (new)
    const Vector x = cg.solveWithGuess(rhs, guess);
    warm_iterations += static_cast<int>(cg.iterations());
    warm_start.ObserveSolution(op, rhs, x);                           // (new)
  }
  std::printf("Eigen CG, %d systems: %d iterations cold, %d with %s\n", kNumSystems,
              cold_iterations, warm_iterations, warm_start.Name().c_str());

  // The hand-written Gauss-Seidel, with your own warm start (and the safeguard's scaling on).
  BlendedWarmStart blended;
  blended.set_safeguard_options({.energy_optimal_scaling = true});
  const warmstart::testing::ChainSystemSequence small_sequence({.num_joints = 8});
  int cold_sweeps = 0, warm_sweeps = 0;
  for (int k = 0; k < kNumSystems; ++k) {
    small_sequence.System(k, &matrix, &rhs);
    Vector cold = Vector::Zero(rhs.size());
    cold_sweeps += HandWrittenGaussSeidel(matrix, rhs, &cold, 1e-6, 100000);
    warmstart::SparseMatrixOperator op(matrix);
    Vector x;
    blended.PredictGuess(op, rhs, &x);
    warm_sweeps += HandWrittenGaussSeidel(matrix, rhs, &x, 1e-6, 100000);
    blended.ObserveSolution(op, rhs, x);
  }
  std::printf("Hand-written Gauss-Seidel, %d systems: %d sweeps cold, %d with %s\n", kNumSystems,
              cold_sweeps, warm_sweeps, blended.Name().c_str());
  return (warm_iterations < cold_iterations && warm_sweeps < cold_sweeps) ? 0 : 1;
}
