// Tests of the loss interface: MseLoss values and gradients, and a caller-supplied energy-norm
// loss (y - y*)' S (y - y*) with a sparse S per sample, checked through the whole network.
#include "gnn/loss.h"

#include <gtest/gtest.h>

#include <Eigen/SparseCore>
#include <cmath>

#include "gnn/backpropagation.h"
#include "test_graphs.h"

namespace gnn {
namespace {

using testing::MakeChainGraph;
using testing::MakeTinyConfig;

// Central differences in double on O(1) losses (see backpropagation_test.cc).
constexpr double kStep = 1e-6;
constexpr double kAbsoluteTolerance = 1e-7;
constexpr double kRelativeTolerance = 1e-5;

// The rod warm start's loss shape: edge outputs stacked per edge, S symmetric positive definite
// and sparse, one per sample (owned by the loss, looked up by sample index).
class EnergyNormLoss final : public Loss {
 public:
  explicit EnergyNormLoss(std::vector<Eigen::SparseMatrix<double>> matrices)
      : matrices_(std::move(matrices)) {}
  double Evaluate(const GraphValues& prediction, const GraphValues& target,
                  const LossContext& context, GraphValues* gradient) const override {
    const Eigen::SparseMatrix<double>& s = matrices_.at(context.sample_index);
    const Eigen::Map<const Eigen::VectorXd> y(prediction.edge.data(), prediction.edge.size());
    const Eigen::Map<const Eigen::VectorXd> y_star(target.edge.data(), target.edge.size());
    const Eigen::VectorXd residual = y - y_star;
    const Eigen::VectorXd s_residual = s * residual;
    if (gradient != nullptr) {
      gradient->node = Eigen::MatrixXd::Zero(prediction.node.rows(), prediction.node.cols());
      gradient->edge.resize(prediction.edge.rows(), prediction.edge.cols());
      Eigen::Map<Eigen::VectorXd>(gradient->edge.data(), gradient->edge.size()) = 2.0 * s_residual;
    }
    return residual.dot(s_residual);
  }

 private:
  std::vector<Eigen::SparseMatrix<double>> matrices_;
};

// A tridiagonal SPD matrix of size `size`.
Eigen::SparseMatrix<double> MakeTridiagonal(int size, double scale) {
  std::vector<Eigen::Triplet<double>> triplets;
  for (int i = 0; i < size; ++i) {
    triplets.emplace_back(i, i, 2.0 * scale);
    if (i + 1 < size) {
      triplets.emplace_back(i, i + 1, -0.5 * scale);
      triplets.emplace_back(i + 1, i, -0.5 * scale);
    }
  }
  Eigen::SparseMatrix<double> matrix(size, size);
  matrix.setFromTriplets(triplets.begin(), triplets.end());
  return matrix;
}

TEST(MseLossTest, ValueIsTheMeanOfSquaredNormalisedResidualsPerOutputType) {
  GraphValues prediction{Eigen::MatrixXd(2, 1), Eigen::MatrixXd(1, 2)};
  prediction.node << 1.0, 4.0;
  prediction.edge << 3.0, -1.0;
  GraphValues target{Eigen::MatrixXd::Zero(2, 1), Eigen::MatrixXd::Zero(1, 2)};
  const Eigen::VectorXd node_norms = Eigen::Vector2d(1.0, 2.0);
  const Eigen::VectorXd edge_norms = Eigen::VectorXd::Constant(1, 1.0);
  LossContext context;
  context.node_output_norms = &node_norms;
  context.edge_output_norms = &edge_norms;
  // nodes: (1^2 + 2^2) / 2 = 2.5; edges: (9 + 1) / 2 = 5.
  EXPECT_DOUBLE_EQ(MseLoss().Evaluate(prediction, target, context, nullptr), 7.5);
  EXPECT_DOUBLE_EQ(MseLoss(2.0, 0.0).Evaluate(prediction, target, context, nullptr), 5.0);
}

TEST(MseLossTest, GradientMatchesFiniteDifferences) {
  GraphValues prediction{Eigen::MatrixXd::Random(3, 4), Eigen::MatrixXd::Random(2, 3)};
  const GraphValues target{Eigen::MatrixXd::Random(3, 4), Eigen::MatrixXd::Random(2, 3)};
  const Eigen::VectorXd node_norms = Eigen::Vector3d(0.5, 1.0, 4.0);
  const Eigen::VectorXd edge_norms = Eigen::Vector2d(2.0, 0.1);
  LossContext context;
  context.node_output_norms = &node_norms;
  context.edge_output_norms = &edge_norms;
  const MseLoss loss;
  GraphValues gradient;
  loss.Evaluate(prediction, target, context, &gradient);
  for (Eigen::MatrixXd* matrix : {&prediction.node, &prediction.edge}) {
    const Eigen::MatrixXd& analytic = matrix == &prediction.node ? gradient.node : gradient.edge;
    for (Eigen::Index i = 0; i < matrix->size(); ++i) {
      const double saved = matrix->data()[i];
      matrix->data()[i] = saved + kStep;
      const double plus = loss.Evaluate(prediction, target, context, nullptr);
      matrix->data()[i] = saved - kStep;
      const double minus = loss.Evaluate(prediction, target, context, nullptr);
      matrix->data()[i] = saved;
      const double numeric = (plus - minus) / (2 * kStep);
      EXPECT_NEAR(analytic.data()[i], numeric,
                  kAbsoluteTolerance + kRelativeTolerance * std::abs(numeric));
    }
  }
}

TEST(CustomLossTest, EnergyNormLossGradientMatchesFiniteDifferencesThroughTheNetwork) {
  const GraphNetworkConfig config = MakeTinyConfig(3, 2, 1, 3);
  const GraphNetworkParameters<double> parameters = InitializeParameters(config, 8);
  Normalizer normalizer = Normalizer::Identity(3, 2, 1, 3);
  normalizer.edge_output_norms << 0.5, 2.0, 1.0;
  const Graph graph = MakeChainGraph(5, 3, 2, 9);
  GraphValues target{Eigen::MatrixXd::Zero(1, 5), Eigen::MatrixXd::Random(3, 4)};
  std::vector<Eigen::SparseMatrix<double>> matrices;
  matrices.push_back(MakeTridiagonal(12, 100.0));  // sample 0: a different scale
  matrices.push_back(MakeTridiagonal(12, 1.0));    // sample 1: the one evaluated
  const EnergyNormLoss loss(matrices);
  LossContext context;
  context.sample_index = 1;
  GraphNetworkParameters<double> gradient = ZeroParameters(config);
  EvaluateLossAndGradient(config, parameters, normalizer, graph, target, loss, context, &gradient);
  Eigen::VectorXd flat, analytic;
  parameters.ToFlat(&flat);
  gradient.ToFlat(&analytic);
  GraphNetworkParameters<double> perturbed = parameters;
  for (Eigen::Index i = 0; i < flat.size(); ++i) {
    Eigen::VectorXd x = flat;
    x(i) = flat(i) + kStep;
    perturbed.FromFlat(x);
    const double plus = EvaluateLossAndGradient(config, perturbed, normalizer, graph, target, loss,
                                                context, nullptr);
    x(i) = flat(i) - kStep;
    perturbed.FromFlat(x);
    const double minus = EvaluateLossAndGradient(config, perturbed, normalizer, graph, target, loss,
                                                 context, nullptr);
    const double numeric = (plus - minus) / (2 * kStep);
    EXPECT_NEAR(analytic(i), numeric, kAbsoluteTolerance + kRelativeTolerance * std::abs(numeric))
        << "parameter " << i;
  }
}

}  // namespace
}  // namespace gnn
