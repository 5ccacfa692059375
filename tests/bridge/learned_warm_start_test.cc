// Tests of the learned warm start: the warm-start conformance suite on a generic chain encoding,
// fallback on encoding failures, and rejection of models that do not fit the encoding.
#include "bridge/learned_warm_start.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "gnn/model_file.h"
#include "warm_start_conformance.h"

namespace bridge {
namespace {

// A physics-free encoding of a 6x6-block system: node i holds block i of b and of diag(A)
// (12 features); edges join neighbouring blocks both ways (one constant feature); the network's
// 6 node outputs are the guess for block i, scaled per row by b_i / A_ii (the Jacobi guess), so a
// network that outputs 1 reproduces one Jacobi step.
class BlockChainEncoding final : public GraphEncoding {
 public:
  static constexpr EncodingShape kShape{12, 1, 6, 0};
  std::string Name() const override { return "block_chain"; }
  bool fail_next = false;

  bool Encode(const warmstart::LinearOperator& op, const warmstart::Vector& rhs, gnn::Graph* graph,
              std::string* error) override {
    if (fail_next) {
      *error = "told to fail";
      return false;
    }
    if (op.rows() % 6 != 0 || !op.Diagonal(&diagonal_)) {
      *error = "not a 6x6-block operator with a diagonal";
      return false;
    }
    const int n = op.rows() / 6;
    graph->node_features.resize(12, n);
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < 6; ++k) {
        graph->node_features(k, i) = static_cast<float>(rhs[6 * i + k]);
        graph->node_features(6 + k, i) = static_cast<float>(diagonal_[6 * i + k]);
      }
    }
    const int m = 2 * std::max(n - 1, 0);
    graph->edge_features.setOnes(1, m);
    graph->senders.resize(m);
    graph->receivers.resize(m);
    for (int i = 0; i + 1 < n; ++i) {
      graph->senders[2 * i] = i, graph->receivers[2 * i] = i + 1;
      graph->senders[2 * i + 1] = i + 1, graph->receivers[2 * i + 1] = i;
    }
    return true;
  }
  void Decode(const gnn::GraphOutputs& outputs, const warmstart::LinearOperator&,
              const warmstart::Vector& rhs, warmstart::Vector* guess) override {
    for (int i = 0; i < outputs.node.cols(); ++i) {
      for (int k = 0; k < 6; ++k) {
        (*guess)[6 * i + k] =
            outputs.node(k, i) * rhs[6 * i + k] / diagonal_[6 * i + k];
      }
    }
  }

 private:
  warmstart::Vector diagonal_;
};

std::shared_ptr<const gnn::GraphNetwork> RandomNetwork(uint64_t seed) {
  return std::make_shared<const gnn::GraphNetwork>(gnn::GraphNetwork::CreateRandom(
      gnn::GraphNetworkConfig::Paper(12, 1, 6, 0), seed));
}

struct LearnedTraits {
  // Random weights: only the safety properties are asserted, not savings.
  static constexpr bool kBeatsZeroOnSmoothSequences = false;
  static std::unique_ptr<warmstart::WarmStart> Make() {
    return std::make_unique<LearnedWarmStart>(RandomNetwork(7),
                                              std::make_shared<BlockChainEncoding>());
  }
};

}  // namespace
}  // namespace bridge

namespace warmstart::conformance {
INSTANTIATE_TYPED_TEST_SUITE_P(Learned, WarmStartConformanceTest, ::bridge::LearnedTraits);
}

namespace bridge {
namespace {

TEST(LearnedWarmStartTest, EncodingFailureFallsBackToZeroAndIsCounted) {
  auto encoding = std::make_shared<BlockChainEncoding>();
  LearnedWarmStart warm_start(RandomNetwork(1), encoding);
  const warmstart::SparseMatrix matrix =
      warmstart::testing::MakeRigidBodyChainSystem({.num_joints = 5});
  warmstart::SparseMatrixOperator op(matrix);
  warmstart::Vector guess;
  warm_start.PredictGuess(op, warmstart::Vector::Ones(30), &guess);
  EXPECT_EQ(warm_start.statistics().num_inferences, 1);
  EXPECT_FALSE(guess.isZero(0.0));
  const double inference_seconds = warm_start.statistics().inference_seconds;
  encoding->fail_next = true;
  warm_start.PredictGuess(op, warmstart::Vector::Ones(30), &guess);
  EXPECT_TRUE(guess.isZero(0.0));
  EXPECT_EQ(warm_start.statistics().num_encoding_failures, 1);
  EXPECT_EQ(warm_start.statistics().last_error, "told to fail");
  // A failed encoding never reaches the network.
  EXPECT_EQ(warm_start.statistics().num_inferences, 1);
  EXPECT_EQ(warm_start.statistics().inference_seconds, inference_seconds);
}

TEST(LearnedWarmStartTest, NonFiniteStateIsRejectedBeforeInference) {
  LearnedWarmStart warm_start(RandomNetwork(2), std::make_shared<BlockChainEncoding>());
  // The encoding reads the operator's diagonal: a NaN there is a non-finite network input.
  const int n = 24;
  warmstart::FunctionOperator op(
      n, [](const Eigen::Ref<const warmstart::Vector>& in, Eigen::Ref<warmstart::Vector> out) {
        out = in;
      },
      [n](warmstart::Vector* d) {
        d->setOnes(n);
        (*d)[3] = std::numeric_limits<double>::quiet_NaN();
      });
  warmstart::Vector guess;
  warm_start.PredictGuess(op, warmstart::Vector::Ones(n), &guess);
  EXPECT_TRUE(guess.isZero(0.0));
  EXPECT_EQ(warm_start.statistics().num_inferences, 0);
  EXPECT_EQ(warm_start.statistics().num_encoding_failures, 1);
  EXPECT_FALSE(warm_start.statistics().last_error.empty());
}

TEST(LearnedWarmStartTest, ModelThatDoesNotFitTheEncodingIsRejectedWithTheField) {
  const std::string path = ::testing::TempDir() + "/mismatched_model.json";
  std::string error;
  ASSERT_TRUE(gnn::SaveModel(
      gnn::GraphNetwork::CreateRandom(gnn::GraphNetworkConfig::Paper(14, 5, 6, 6), 3), path, &error))
      << error;
  EXPECT_EQ(LoadNetworkFor(path, BlockChainEncoding::kShape, &error), nullptr);
  EXPECT_NE(error.find("node_input_size"), std::string::npos) << error;
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_EQ(LoadNetworkFor(path, {14, 5, 6, 6}, &error) == nullptr, false) << error;
  EXPECT_EQ(LoadNetworkFor(path + ".missing", {14, 5, 6, 6}, &error), nullptr);
  EXPECT_NE(error.find(path + ".missing: cannot open the file for reading"), std::string::npos)
      << error;
  std::remove(path.c_str());
}

}  // namespace
}  // namespace bridge
