// Instantiates the solver conformance suite for every solver of the warmstart library.
#include "solver_conformance.h"

#include "warmstart/block_cholesky_solver.h"
#include "warmstart/cholmod_solver.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/deflated_conjugate_gradient.h"
#include "warmstart/gauss_seidel.h"

namespace warmstart::conformance {
namespace {

template <PreconditionerType kPreconditioner>
struct ConjugateGradientTraits {
  static constexpr int kMaxIterations = 20000;
  static std::unique_ptr<LinearSolver> Make() {
    ConjugateGradientOptions options;
    options.preconditioner = kPreconditioner;
    options.block_size = 6;
    return std::make_unique<ConjugateGradientSolver>(options);
  }
};

template <int kBlockSize, SweepType kSweep, int kRelaxationPercent>
struct GaussSeidelTraits {
  static constexpr int kMaxIterations = 20000;
  static std::unique_ptr<LinearSolver> Make() {
    GaussSeidelOptions options;
    options.block_size = kBlockSize;
    options.sweep = kSweep;
    options.relaxation = kRelaxationPercent / 100.0;
    return std::make_unique<GaussSeidelSolver>(options);
  }
};

template <CholmodFactorization kFactorization>
struct CholmodTraits {
  static constexpr int kMaxIterations = 2;
  static std::unique_ptr<LinearSolver> Make() {
    CholmodOptions options;
    options.factorization = kFactorization;
    return std::make_unique<CholmodSolver>(options);
  }
};

// The block Cholesky with its default partition: the suite's operators have no layout, so
// uniform blocks of 6 rows (other partitions: tests/warmstart/block_cholesky_solver_test.cc; on
// the random patterns here, smaller blocks only cost time: 5 s for blocks of 4, 15 s of 1).
struct BlockCholeskyTraits {
  static constexpr int kMaxIterations = 2;
  static std::unique_ptr<LinearSolver> Make() { return std::make_unique<BlockCholeskySolver>(); }
};

// How a deflated solver enters each test: with no space yet, with the space it harvested from a
// solve of the same system with another right-hand side (so every conformance system is solved
// with real deflation), or with a random space of the right size (garbage the safeguard keeps).
enum class Priming { kNone, kHarvested, kRandom };

// Deflated CG that primes its space before every solve as `kPriming` says, then solves.
template <Priming kPriming>
class PrimedDeflatedSolver final : public LinearSolver {
 public:
  std::string Name() const override { return "primed " + inner_.Name(); }
  SolverRequirements requirements() const override { return inner_.requirements(); }

 protected:
  void DoSolve(const LinearOperator& op, const Vector& rhs, const StoppingCriteria& criteria,
               const Bounds* bounds, Vector* x, SolveSummary* summary) override {
    const int n = op.rows();
    if (kPriming == Priming::kHarvested) {
      Vector other_rhs = Vector::LinSpaced(n, 1.0, -0.5), other_x;
      inner_.Solve(op, other_rhs, {20000, 1e-10, 0.0}, &other_x);
    } else if (kPriming == Priming::kRandom) {
      std::srand(static_cast<unsigned>(n));
      inner_.SetRecycledSpace(Matrix::Random(n, std::min(n, 8)));
    }
    *summary = inner_.Solve(op, rhs, criteria, x, bounds);
  }

 private:
  DeflatedConjugateGradientSolver inner_;
};

template <Priming kPriming>
struct DeflatedTraits {
  static constexpr int kMaxIterations = 20000;
  static std::unique_ptr<LinearSolver> Make() {
    if (kPriming == Priming::kNone) return std::make_unique<DeflatedConjugateGradientSolver>();
    return std::make_unique<PrimedDeflatedSolver<kPriming>>();
  }
};

using Solvers = ::testing::Types<
    ConjugateGradientTraits<PreconditionerType::kNone>,
    ConjugateGradientTraits<PreconditionerType::kJacobi>,
    ConjugateGradientTraits<PreconditionerType::kBlockJacobi>,
    ConjugateGradientTraits<PreconditionerType::kIncompleteCholesky>,
    GaussSeidelTraits<1, SweepType::kForward, 100>, GaussSeidelTraits<6, SweepType::kForward, 100>,
    GaussSeidelTraits<6, SweepType::kSymmetric, 100>, GaussSeidelTraits<1, SweepType::kForward, 130>,
    CholmodTraits<CholmodFactorization::kSimplicial>,
    CholmodTraits<CholmodFactorization::kSupernodal>, BlockCholeskyTraits,
    DeflatedTraits<Priming::kNone>,
    DeflatedTraits<Priming::kHarvested>, DeflatedTraits<Priming::kRandom>>;
INSTANTIATE_TYPED_TEST_SUITE_P(Warmstart, SolverConformanceTest, Solvers);

}  // namespace
}  // namespace warmstart::conformance
