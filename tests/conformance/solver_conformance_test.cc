// Instantiates the solver conformance suite for every solver of the warmstart library.
#include "solver_conformance.h"

#include "warmstart/cholmod_solver.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/gauss_seidel.h"

namespace warmstart::conformance {
namespace {

template <PreconditionerType kPreconditioner, bool kFree>
struct ConjugateGradientTraits {
  static constexpr bool kIterative = true;
  static constexpr bool kMatrixFree = kFree;
  static constexpr int kMaxIterations = 20000;
  static std::unique_ptr<LinearSolver> Make(const StoppingCriteria& stopping) {
    ConjugateGradientOptions options;
    options.preconditioner = kPreconditioner;
    options.block_size = 6;
    auto solver = std::make_unique<ConjugateGradientSolver>(options);
    solver->SetStoppingCriteria(stopping);
    return solver;
  }
};

template <int kBlockSize, SweepType kSweep, int kRelaxationPercent>
struct GaussSeidelTraits {
  static constexpr bool kIterative = true;
  static constexpr bool kMatrixFree = false;
  static constexpr int kMaxIterations = 20000;
  static std::unique_ptr<LinearSolver> Make(const StoppingCriteria& stopping) {
    GaussSeidelOptions options;
    options.block_size = kBlockSize;
    options.sweep = kSweep;
    options.relaxation = kRelaxationPercent / 100.0;
    auto solver = std::make_unique<GaussSeidelSolver>(options);
    solver->SetStoppingCriteria(stopping);
    return solver;
  }
};

template <CholmodFactorization kFactorization>
struct CholmodTraits {
  static constexpr bool kIterative = false;
  static constexpr bool kMatrixFree = false;
  static constexpr int kMaxIterations = 2;
  static std::unique_ptr<LinearSolver> Make(const StoppingCriteria& stopping) {
    CholmodOptions options;
    options.factorization = kFactorization;
    auto solver = std::make_unique<CholmodSolver>(options);
    solver->SetStoppingCriteria(stopping);
    return solver;
  }
};

using Solvers = ::testing::Types<
    ConjugateGradientTraits<PreconditionerType::kNone, true>,
    ConjugateGradientTraits<PreconditionerType::kJacobi, true>,
    ConjugateGradientTraits<PreconditionerType::kBlockJacobi, true>,
    ConjugateGradientTraits<PreconditionerType::kIncompleteCholesky, false>,
    GaussSeidelTraits<1, SweepType::kForward, 100>, GaussSeidelTraits<6, SweepType::kForward, 100>,
    GaussSeidelTraits<6, SweepType::kSymmetric, 100>, GaussSeidelTraits<1, SweepType::kForward, 130>,
    CholmodTraits<CholmodFactorization::kSimplicial>,
    CholmodTraits<CholmodFactorization::kSupernodal>>;
INSTANTIATE_TYPED_TEST_SUITE_P(Warmstart, SolverConformanceTest, Solvers);

}  // namespace
}  // namespace warmstart::conformance
