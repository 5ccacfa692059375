// Checks the projection system: the block assembly equals the dense J M^-1 J^T + alpha_tilde, and
// the CSR, block and matrix-free applies agree.
#include "rod/projection_system.h"

#include <algorithm>
#include <cstdint>
#include <limits>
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
  system.Assemble(lin.jacobians_a, lin.jacobians_b, lin.inverse_masses, h);
  const Eigen::MatrixXd dense = DenseSystem(model, lin, h);
  const Eigen::MatrixXd assembled = Eigen::MatrixXd(*system.sparse_matrix());
  EXPECT_LT((assembled - dense).norm(), kAgreement * dense.norm());
  // Assembling again into the same pattern gives the same matrix (no stale values).
  system.Assemble(lin.jacobians_a, lin.jacobians_b, lin.inverse_masses, h);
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
    system.Assemble(lin.jacobians_a, lin.jacobians_b, lin.inverse_masses, 0.01);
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
  system.Assemble(lin.jacobians_a, lin.jacobians_b, lin.inverse_masses, 0.02);
  const int last_of_first_rod = model.rods()[0].num_joints - 1;
  EXPECT_TRUE(system.IsBlockTridiagonal());
  EXPECT_EQ(system.upper_blocks()[last_of_first_rod].norm(), 0.0);
  EXPECT_GT(system.upper_blocks()[last_of_first_rod - 1].norm(), 0.0);
}

// Rows of any size between any segments (joints, then 1-row contacts against the world, a 3-row
// and a 1-row block between segments of different rods, and a 6-row block between
// non-neighbours of one rod): every form applies J W J^T + alpha_tilde, the CSR matrix is the
// dense product, and the layout keys the blocks.
TEST(ProjectionSystemTest, BlocksOfAnySizeBetweenAnySegmentsGiveTheDenseProduct) {
  const RodModel model = TwoRodModel();
  RodState state = MakeInitialState(model);
  const Linearization joints = Linearize(model, &state);
  std::vector<ConstraintBlock> blocks = JointBlocks(model);
  std::vector<Matrix6> jacobians_a = joints.jacobians_a, jacobians_b = joints.jacobians_b;
  std::mt19937 random(kSeed + 2);
  std::normal_distribution<double> normal;
  auto add = [&](int size, int a, int b, ConstraintKind kind, std::uint32_t first,
                 std::uint32_t second) {
    ConstraintBlock block;
    block.size = size;
    block.segment_a = a;
    block.segment_b = b;
    block.key.kind = kind;
    block.key.first = first;
    block.key.second = second;
    for (int r = 0; r < size; ++r) block.compliance[r] = 1e-7 * (1 + r);
    blocks.push_back(block);
    Matrix6 ja = Matrix6::Zero(), jb = Matrix6::Zero();
    for (int r = 0; r < size; ++r) {
      for (int c = 0; c < 6; ++c) {
        ja(r, c) = normal(random);
        jb(r, c) = b >= 0 ? normal(random) : 0.0;
      }
    }
    jacobians_a.push_back(ja);
    jacobians_b.push_back(jb);
  };
  add(1, 3, -1, ConstraintKind::kGroundContact, 3, 0);
  add(1, 3, -1, ConstraintKind::kGroundContact, 3, 1);
  add(3, 2, 9, ConstraintKind::kRodContact, 2, 9);
  add(1, 4, 12, ConstraintKind::kRodContact, 4, 12);
  add(6, 1, 5, ConstraintKind::kJunction, 0, 0);
  const double h = 0.01;
  const int num_segments = model.num_segments();
  int rows = 0;
  for (const ConstraintBlock& block : blocks) rows += block.size;
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(rows, 6 * num_segments);
  Eigen::MatrixXd inverse_mass = Eigen::MatrixXd::Zero(6 * num_segments, 6 * num_segments);
  Eigen::VectorXd alpha(rows);
  for (size_t i = 0, row = 0; i < blocks.size(); row += blocks[i].size, ++i) {
    const ConstraintBlock& block = blocks[i];
    const int size = block.size;
    jacobian.block(row, 6 * block.segment_a, size, 6) = jacobians_a[i].topRows(size);
    if (block.segment_b >= 0) {
      jacobian.block(row, 6 * block.segment_b, size, 6) = jacobians_b[i].topRows(size);
    }
    alpha.segment(row, size) = block.compliance.head(size) / (h * h);
  }
  for (int s = 0; s < num_segments; ++s) {
    inverse_mass.block<6, 6>(6 * s, 6 * s) = joints.inverse_masses[s];
  }
  Eigen::MatrixXd dense = jacobian * inverse_mass * jacobian.transpose();
  dense.diagonal() += alpha;
  Eigen::VectorXd x(rows);
  for (int i = 0; i < rows; ++i) x[i] = normal(random);
  const Eigen::VectorXd expected = dense * x;
  for (OperatorForm form :
       {OperatorForm::kAssembled, OperatorForm::kBlocks, OperatorForm::kMatrixFree}) {
    SCOPED_TRACE(OperatorFormToString(form));
    ProjectionSystem system;
    system.SetStructure(blocks, model, form);
    system.Assemble(jacobians_a, jacobians_b, joints.inverse_masses, h);
    ASSERT_EQ(system.rows(), rows);
    EXPECT_FALSE(system.IsBlockTridiagonal());
    Eigen::VectorXd y(rows);
    system.Apply(x, y);
    EXPECT_LT((y - expected).norm(), kAgreement * expected.norm());
    warmstart::Vector diagonal;
    ASSERT_TRUE(system.Diagonal(&diagonal));
    EXPECT_LT((diagonal - dense.diagonal()).norm(), kAgreement * dense.diagonal().norm());
    std::vector<warmstart::Matrix> diagonal_blocks;
    ASSERT_TRUE(system.BlockDiagonal(4, &diagonal_blocks));
    for (size_t b = 0; b < diagonal_blocks.size(); ++b) {
      const int start = static_cast<int>(4 * b);
      const int length = static_cast<int>(diagonal_blocks[b].rows());
      EXPECT_LT((diagonal_blocks[b] - dense.block(start, start, length, length)).norm(),
                kAgreement * dense.norm());
    }
    if (form != OperatorForm::kMatrixFree) {
      EXPECT_LT((Eigen::MatrixXd(*system.sparse_matrix()) - dense).norm(),
                kAgreement * dense.norm());
    }
    std::string error;
    ASSERT_TRUE(system.layout()->IsValid(rows, &error)) << error;
    EXPECT_EQ(system.layout()->num_blocks(), static_cast<int>(blocks.size()));
    EXPECT_EQ(ConstraintKey::Unpack(system.layout()->block_keys.back()).kind,
              ConstraintKind::kJunction);
    EXPECT_TRUE(system.AllEntriesFinite());
  }
}

TEST(ProjectionSystemTest, ReassemblingTheBlocksAfterTheJointsEqualsAFullAssembly) {
  // The active-set loop changes the contact blocks (after the joints') between solves: their
  // Jacobians (a row that enters or leaves S) and compliances. ReassembleFrom refills those
  // blocks only and must give exactly the values of a full assembly (the same products in the
  // same order); after a new structure it must assemble everything.
  const RodModel model = TwoRodModel();
  RodState state = MakeInitialState(model);
  const Linearization joints = Linearize(model, &state);
  std::vector<ConstraintBlock> blocks = JointBlocks(model);
  std::vector<Matrix6> jacobians_a = joints.jacobians_a, jacobians_b = joints.jacobians_b;
  std::mt19937 random(kSeed + 3);
  std::normal_distribution<double> normal;
  auto random_rows = [&](int size) {
    Matrix6 jacobian = Matrix6::Zero();
    for (int r = 0; r < size; ++r) {
      for (int c = 0; c < 6; ++c) jacobian(r, c) = normal(random);
    }
    return jacobian;
  };
  const int segment_pairs[][2] = {{3, -1}, {2, 9}, {4, 12}, {4, 3}};
  for (const auto& pair : segment_pairs) {
    ConstraintBlock block;
    block.size = 1;
    block.segment_a = pair[0];
    block.segment_b = pair[1];
    block.key.kind = pair[1] < 0 ? ConstraintKind::kGroundContact : ConstraintKind::kRodContact;
    block.key.first = static_cast<std::uint32_t>(pair[0]);
    block.key.second = static_cast<std::uint32_t>(std::max(pair[1], 0));
    block.compliance[0] = 1e-7;
    blocks.push_back(block);
    jacobians_a.push_back(random_rows(1));
    jacobians_b.push_back(pair[1] >= 0 ? random_rows(1) : Matrix6::Zero());
  }
  const int first_contact = model.num_joints();
  const int num_blocks = static_cast<int>(blocks.size());
  const double h = 0.01;
  for (OperatorForm form :
       {OperatorForm::kAssembled, OperatorForm::kBlocks, OperatorForm::kMatrixFree}) {
    SCOPED_TRACE(OperatorFormToString(form));
    ProjectionSystem partial, full;
    partial.SetStructure(blocks, model, form);
    full.SetStructure(blocks, model, form);
    partial.Assemble(jacobians_a, jacobians_b, joints.inverse_masses, h);
    // An update of the loop: one contact leaves S (zero Jacobian, its diagonal alone), another
    // gets new rows, a third a new compliance.
    jacobians_a[first_contact].setZero();
    partial.set_block_compliance(first_contact, Vector6::Constant(2e-4));
    full.set_block_compliance(first_contact, Vector6::Constant(2e-4));
    jacobians_a[first_contact + 1] = random_rows(1);
    jacobians_b[first_contact + 1] = random_rows(1);
    partial.set_block_compliance(first_contact + 2, Vector6::Constant(3e-6));
    full.set_block_compliance(first_contact + 2, Vector6::Constant(3e-6));
    partial.ReassembleFrom(first_contact, jacobians_a, jacobians_b, joints.inverse_masses, h);
    full.Assemble(jacobians_a, jacobians_b, joints.inverse_masses, h);
    const int rows = full.rows();
    Eigen::VectorXd v(rows), y_partial(rows), y_full(rows);
    for (int i = 0; i < rows; ++i) v[i] = normal(random);
    partial.Apply(v, y_partial);
    full.Apply(v, y_full);
    EXPECT_EQ(y_partial, y_full);
    if (form != OperatorForm::kMatrixFree) {
      EXPECT_EQ(Eigen::MatrixXd(*partial.sparse_matrix()), Eigen::MatrixXd(*full.sparse_matrix()));
    }
    EXPECT_TRUE(partial.AllEntriesFinite());
    // A new structure (here the same blocks again) with new joint Jacobians: ReassembleFrom
    // cannot keep the joints' old values and must assemble them too.
    partial.SetStructure(blocks, model, form);
    full.SetStructure(blocks, model, form);
    for (int j = 0; j < first_contact; ++j) jacobians_a[j] *= 1.5;
    partial.ReassembleFrom(first_contact, jacobians_a, jacobians_b, joints.inverse_masses, h);
    full.Assemble(jacobians_a, jacobians_b, joints.inverse_masses, h);
    partial.Apply(v, y_partial);
    full.Apply(v, y_full);
    EXPECT_EQ(y_partial, y_full);
    // A non-finite contact block is reported, and the next partial assembly of finite values
    // clears it only after assembling everything.
    jacobians_a[num_blocks - 1](0, 0) = std::numeric_limits<double>::quiet_NaN();
    partial.ReassembleFrom(first_contact, jacobians_a, jacobians_b, joints.inverse_masses, h);
    EXPECT_FALSE(partial.AllEntriesFinite());
    jacobians_a[num_blocks - 1](0, 0) = 1.0;
    partial.ReassembleFrom(first_contact, jacobians_a, jacobians_b, joints.inverse_masses, h);
    full.Assemble(jacobians_a, jacobians_b, joints.inverse_masses, h);
    EXPECT_TRUE(partial.AllEntriesFinite());
    partial.Apply(v, y_partial);
    full.Apply(v, y_full);
    EXPECT_EQ(y_partial, y_full);
    for (int j = 0; j < first_contact; ++j) jacobians_a[j] /= 1.5;
  }
}

TEST(ProjectionSystemTest, KeysRoundTripAndDifferForEveryField) {
  ConstraintKey key{ConstraintKind::kRodContact, 123456, 7654321, 3};
  const ConstraintKey back = ConstraintKey::Unpack(key.Pack());
  EXPECT_EQ(back.kind, key.kind);
  EXPECT_EQ(back.first, key.first);
  EXPECT_EQ(back.second, key.second);
  EXPECT_EQ(back.feature, key.feature);
  for (ConstraintKey other : {ConstraintKey{ConstraintKind::kGroundContact, 123456, 7654321, 3},
                              ConstraintKey{ConstraintKind::kRodContact, 123457, 7654321, 3},
                              ConstraintKey{ConstraintKind::kRodContact, 123456, 7654320, 3},
                              ConstraintKey{ConstraintKind::kRodContact, 123456, 7654321, 2}}) {
    EXPECT_NE(other.Pack(), key.Pack());
  }
}

TEST(ProjectionSystemTest, CorrectionBoundsFollowTheMultipliers) {
  const RodModel model = TwoRodModel();
  std::vector<ConstraintBlock> blocks = JointBlocks(model);
  ConstraintBlock contact;
  contact.size = 1;
  contact.segment_a = 2;
  contact.key.kind = ConstraintKind::kGroundContact;
  contact.lower[0] = 0.0;  // a unilateral contact: lambda >= 0
  blocks.push_back(contact);
  ProjectionSystem system;
  system.SetStructure(blocks, model, OperatorForm::kBlocks);
  ASSERT_TRUE(system.HasBounds());
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(system.rows());
  lambda[system.rows() - 1] = 0.25;
  warmstart::Bounds bounds;
  system.CorrectionBounds(lambda, &bounds);
  EXPECT_EQ(bounds.lower[system.rows() - 1], -0.25);  // dlambda >= -lambda
  EXPECT_EQ(bounds.upper[system.rows() - 1], std::numeric_limits<double>::infinity());
  EXPECT_EQ(bounds.lower[0], -std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace rod
