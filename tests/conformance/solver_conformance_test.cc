// Instantiates the solver conformance suite for every solver of the warmstart library.
#include "solver_conformance.h"

#include "warmstart/cholmod_solver.h"
#include "warmstart/conjugate_gradient.h"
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

using Solvers = ::testing::Types<
    ConjugateGradientTraits<PreconditionerType::kNone>,
    ConjugateGradientTraits<PreconditionerType::kJacobi>,
    ConjugateGradientTraits<PreconditionerType::kBlockJacobi>,
    ConjugateGradientTraits<PreconditionerType::kIncompleteCholesky>,
    GaussSeidelTraits<1, SweepType::kForward, 100>, GaussSeidelTraits<6, SweepType::kForward, 100>,
    GaussSeidelTraits<6, SweepType::kSymmetric, 100>, GaussSeidelTraits<1, SweepType::kForward, 130>,
    CholmodTraits<CholmodFactorization::kSimplicial>,
    CholmodTraits<CholmodFactorization::kSupernodal>>;
INSTANTIATE_TYPED_TEST_SUITE_P(Warmstart, SolverConformanceTest, Solvers);

}  // namespace
}  // namespace warmstart::conformance
