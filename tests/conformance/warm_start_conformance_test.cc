// Instantiates the warm-start conformance suite for the classical warm starts, plain and with the
// energy-optimal scaling of the safeguard.
#include "warm_start_conformance.h"

#include "warmstart/deflated_conjugate_gradient.h"

namespace warmstart::conformance {
namespace {

template <WarmStartType kType, int kParameter, bool kScaled>
struct ClassicalTraits {
  static constexpr bool kBeatsZeroOnSmoothSequences = kType != WarmStartType::kZero;
  static std::unique_ptr<WarmStart> Make() {
    ClassicalWarmStartOptions options;
    options.type = kType;
    options.extrapolation_order = kType == WarmStartType::kExtrapolation ? kParameter : 1;
    options.projection_num_vectors = kType == WarmStartType::kProjection ? kParameter : 4;
    options.safeguard.energy_optimal_scaling = kScaled;
    std::string error;
    auto warm_start = CreateClassicalWarmStart(options, &error);
    EXPECT_NE(warm_start, nullptr) << error;
    return warm_start;
  }
};

using WarmStarts = ::testing::Types<
    ClassicalTraits<WarmStartType::kZero, 0, false>,
    ClassicalTraits<WarmStartType::kPrevious, 0, false>,
    ClassicalTraits<WarmStartType::kPrevious, 0, true>,
    ClassicalTraits<WarmStartType::kExtrapolation, 1, false>,
    ClassicalTraits<WarmStartType::kExtrapolation, 2, false>,
    ClassicalTraits<WarmStartType::kExtrapolation, 2, true>,
    ClassicalTraits<WarmStartType::kProjection, 1, false>,
    ClassicalTraits<WarmStartType::kProjection, 4, false>,
    ClassicalTraits<WarmStartType::kProjection, 8, true>>;
INSTANTIATE_TYPED_TEST_SUITE_P(Classical, WarmStartConformanceTest, WarmStarts);

// A guess paired with deflated CG's recycled space (the space is the solver's; the pairing must
// pass every property of a warm start, and zero + recycled(8) must beat zero with plain CG).
template <WarmStartType kType>
struct RecycledTraits {
  static constexpr bool kBeatsZeroOnSmoothSequences = true;
  static constexpr bool kCarriesHistoryByKey = kType != WarmStartType::kZero;
  static std::unique_ptr<WarmStart> Make() { return ClassicalTraits<kType, 4, false>::Make(); }
  static std::unique_ptr<LinearSolver> MakeSolver() {
    return std::make_unique<DeflatedConjugateGradientSolver>();
  }
};

using RecycledPairings =
    ::testing::Types<RecycledTraits<WarmStartType::kZero>, RecycledTraits<WarmStartType::kProjection>>;
INSTANTIATE_TYPED_TEST_SUITE_P(Recycled, WarmStartConformanceTest, RecycledPairings);

}  // namespace
}  // namespace warmstart::conformance
