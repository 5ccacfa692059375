// Checks the projection system: the block assembly equals the dense J M^-1 J^T + alpha_tilde, and
// the CSR, block and matrix-free applies agree.
#include "rod/projection_system.h"

#include <random>

#include <gtest/gtest.h>

#include "rod/rod_kernels.h"
#include "rod/rod_state.h"

namespace rod {
namespace {

constexpr double kAgreement = 1e-12;  // relative; sums of a few dozen products
constexpr unsigned kSeed = 7;

struct Linearization {
  std::vector<Matrix6> jacobians_a, jacobians_b, inverse_masses;
};

// A two-rod model in a randomly perturbed pose, linearised.
RodModel TwoRodModel() {
  RodDescription first;
  first.num_segments = 7;
  RodDescription second;
  second.shape = RodShape::kHelix;
  second.num_segments = 9;
  second.fixed = FixedEnds::kBoth;
  RodModel model;
  std::string error;
  EXPECT_TRUE(RodModel::Build({first, second}, {}, &model, &error)) << error;
  return model;
}

Linearization Linearize(const RodModel& model, RodState* state) {
  std::mt19937 random(kSeed);
  std::normal_distribution<double> normal(0.0, 0.1);
  for (int s = 0; s < model.num_segments(); ++s) {
    state->positions[s] += Vector3(normal(random), normal(random), normal(random));
    ApplyRotation(Vector3(normal(random), normal(random), normal(random)),
                  &state->orientations[s]);
  }
  Linearization result;
  for (const Joint& joint : model.joints()) {
    Matrix6 ja, jb;
    EvaluateJoint(joint, state->positions[joint.a], state->orientations[joint.a],
                  state->positions[joint.b], state->orientations[joint.b], nullptr, &ja, &jb);
    result.jacobians_a.push_back(ja);
    result.jacobians_b.push_back(jb);
  }
  for (int s = 0; s < model.num_segments(); ++s) {
    result.inverse_masses.push_back(InverseMassMatrix(model.segments()[s], state->orientations[s]));
  }
  return result;
}

Eigen::MatrixXd DenseSystem(const RodModel& model, const Linearization& lin, double h) {
  const int rows = model.num_constraint_rows();
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(rows, 6 * model.num_segments());
  Eigen::MatrixXd inverse_mass = Eigen::MatrixXd::Zero(6 * model.num_segments(), 6 * model.num_segments());
  Eigen::VectorXd alpha(rows);
  for (int j = 0; j < model.num_joints(); ++j) {
    const Joint& joint = model.joints()[j];
    jacobian.block<6, 6>(6 * j, 6 * joint.a) = lin.jacobians_a[j];
    jacobian.block<6, 6>(6 * j, 6 * joint.b) = lin.jacobians_b[j];
    alpha.segment<6>(6 * j) = joint.compliance / (h * h);
  }
  for (int s = 0; s < model.num_segments(); ++s) {
    inverse_mass.block<6, 6>(6 * s, 6 * s) = lin.inverse_masses[s];
  }
  Eigen::MatrixXd system = jacobian * inverse_mass * jacobian.transpose();
  system.diagonal() += alpha;
  return system;
}

TEST(ProjectionSystemTest, AssembledMatrixEqualsTheDenseProduct) {
  const RodModel model = TwoRodModel();
  RodState state = MakeInitialState(model);
  const Linearization lin = Linearize(model, &state);
  const double h = 0.02;
  ProjectionSystem system;
  system.Initialize(model, OperatorForm::kAssembled);
  system.Assemble(model, lin.jacobians_a, lin.jacobians_b, lin.inverse_masses, h);
  const Eigen::MatrixXd dense = DenseSystem(model, lin, h);
  const Eigen::MatrixXd assembled = Eigen::MatrixXd(*system.sparse_matrix());
  EXPECT_LT((assembled - dense).norm(), kAgreement * dense.norm());
  // Assembling again into the same pattern gives the same matrix (no stale values).
  system.Assemble(model, lin.jacobians_a, lin.jacobians_b, lin.inverse_masses, h);
  EXPECT_LT((Eigen::MatrixXd(*system.sparse_matrix()) - dense).norm(), kAgreement * dense.norm());
}

TEST(ProjectionSystemTest, AllOperatorFormsApplyTheSameMatrix) {
  const RodModel model = TwoRodModel();
  RodState state = MakeInitialState(model);
  const Linearization lin = Linearize(model, &state);
  const Eigen::MatrixXd dense = DenseSystem(model, lin, 0.01);
  std::mt19937 random(kSeed + 1);
  std::normal_distribution<double> normal;
  Eigen::VectorXd x(model.num_constraint_rows());
  for (int i = 0; i < x.size(); ++i) x[i] = normal(random);
  const Eigen::VectorXd expected = dense * x;
  for (OperatorForm form : {OperatorForm::kAssembled, OperatorForm::kBlocks, OperatorForm::kMatrixFree}) {
    ProjectionSystem system;
    system.Initialize(model, form);
    system.Assemble(model, lin.jacobians_a, lin.jacobians_b, lin.inverse_masses, 0.01);
    Eigen::VectorXd y(x.size());
    system.Apply(x, y);
    EXPECT_LT((y - expected).norm(), kAgreement * expected.norm()) << OperatorFormToString(form);
    warmstart::Vector diagonal;
    ASSERT_TRUE(system.Diagonal(&diagonal));
    EXPECT_LT((diagonal - dense.diagonal()).norm(), kAgreement * dense.diagonal().norm());
    std::vector<warmstart::Matrix> blocks;
    ASSERT_TRUE(system.BlockDiagonal(6, &blocks));
    EXPECT_LT((blocks[3] - dense.block<6, 6>(18, 18)).norm(), kAgreement * dense.norm());
    EXPECT_EQ(system.sparse_matrix() == nullptr, form == OperatorForm::kMatrixFree);
  }
}

TEST(ProjectionSystemTest, JointsOfDifferentRodsAreNotCoupled) {
  const RodModel model = TwoRodModel();
  RodState state = MakeInitialState(model);
  const Linearization lin = Linearize(model, &state);
  ProjectionSystem system;
  system.Initialize(model, OperatorForm::kBlocks);
  system.Assemble(model, lin.jacobians_a, lin.jacobians_b, lin.inverse_masses, 0.02);
  const int last_of_first_rod = model.rods()[0].num_joints - 1;
  EXPECT_EQ(system.upper_blocks()[last_of_first_rod].norm(), 0.0);
  EXPECT_GT(system.upper_blocks()[last_of_first_rod - 1].norm(), 0.0);
}

}  // namespace
}  // namespace rod
