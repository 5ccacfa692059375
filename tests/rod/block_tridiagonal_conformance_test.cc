// The solver conformance suite for the rod's chain solver (block LDL^T): it must pass every
// property every solver passes, and reject the patterns it does not solve as invalid input.
#include "rod/block_tridiagonal_solver.h"

#include "solver_conformance.h"

namespace warmstart::conformance {
namespace {

struct BlockTridiagonalTraits {
  static constexpr int kMaxIterations = 2;
  static std::unique_ptr<LinearSolver> Make() { return std::make_unique<rod::BlockTridiagonalSolver>(); }
};

INSTANTIATE_TYPED_TEST_SUITE_P(Rod, SolverConformanceTest, BlockTridiagonalTraits);

}  // namespace
}  // namespace warmstart::conformance
