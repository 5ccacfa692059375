// The solver conformance suite for the rod's tree solver (block LDL^T in tree order): every
// property every solver has, on the suite's sparse matrices, which it must solve when their 6x6
// block graph is a tree of cliques (chains, trees of rigid bodies) and reject otherwise, naming
// the pattern. Then the same properties on projection systems of a rod tree (every operator
// form) and the refusals of a loop of rods and of a block that is not a joint.
#include <Eigen/Cholesky>
#include <cmath>
#include <numbers>

#include "rod/projection_system.h"
#include "rod/rod_kernels.h"
#include "rod/tree_ldlt_solver.h"
#include "assembly_descriptions.h"
#include "solver_conformance.h"

namespace warmstart::conformance {
namespace {

struct TreeLdltTraits {
  static constexpr int kMaxIterations = 2;
  static std::unique_ptr<LinearSolver> Make() { return std::make_unique<rod::TreeLdltSolver>(); }
};

INSTANTIATE_TYPED_TEST_SUITE_P(RodTree, SolverConformanceTest, TreeLdltTraits);

using rod::EndToStart;
using rod::FixedEnds;
using rod::JunctionDescription;
using rod::JunctionType;
using rod::ProjectionSystem;
using rod::RodDescription;
using rod::Straight;
using rod::Vector3;

// A stem with three branches, each with two twigs (10 rods, loop-free), or a square of four
// rods closed at its corners (one loop).
void Tree(std::vector<RodDescription>* rods, std::vector<JunctionDescription>* junctions) {
  rods->push_back(Straight(6, 1.0, Vector3::Zero(), Vector3::UnitY(), FixedEnds::kFirst));
  for (int b = 0; b < 3; ++b) {
    const double azimuth = 2.0 * std::numbers::pi * b / 3.0;
    const Vector3 direction(0.6 * std::cos(azimuth), 0.8, 0.6 * std::sin(azimuth));
    const int branch = static_cast<int>(rods->size());
    rods->push_back(Straight(4, 0.6, Vector3(0, 1, 0), direction, FixedEnds::kNone));
    junctions->push_back(EndToStart(0, branch, JunctionType::kElastic));
    const Vector3 tip = Vector3(0, 1, 0) + 0.6 * direction.normalized();
    for (int t = 0; t < 2; ++t) {
      rods->push_back(Straight(3, 0.3, tip, direction.normalized() + Vector3(t ? -0.4 : 0.4, 0, 0.3),
                               FixedEnds::kNone));
      junctions->push_back(
          EndToStart(branch, static_cast<int>(rods->size()) - 1, JunctionType::kElastic));
    }
  }
}
void Square(std::vector<RodDescription>* rods, std::vector<JunctionDescription>* junctions) {
  *rods = {Straight(4, 1.0, Vector3(0, 0, 0), Vector3::UnitX(), FixedEnds::kFirst),
           Straight(4, 1.0, Vector3(1, 0, 0), Vector3::UnitZ(), FixedEnds::kNone),
           Straight(4, 1.0, Vector3(1, 0, 1), -Vector3::UnitX(), FixedEnds::kNone),
           Straight(4, 1.0, Vector3(0, 0, 1), -Vector3::UnitZ(), FixedEnds::kNone)};
  // Segment 0 of rod 0 is fixed: the loop closes on its segment 1.
  const JunctionType elastic = JunctionType::kElastic;
  *junctions = {EndToStart(0, 1, elastic), EndToStart(1, 2, elastic), EndToStart(2, 3, elastic),
                EndToStart(3, 0, elastic, 1)};
}

// The model's projection system in a bent state (so that the couplings are not those of the
// straight rest pose), with `extra` blocks after the joints.
struct RodSystem {
  rod::RodModel model;
  ProjectionSystem system;
  std::vector<rod::Matrix6> ja, jb, w;
};
std::unique_ptr<RodSystem> MakeRodSystem(bool loop, rod::OperatorForm form,
                                         const std::vector<rod::ConstraintBlock>& extra = {}) {
  auto result = std::make_unique<RodSystem>();
  std::vector<RodDescription> rods;
  std::vector<JunctionDescription> junctions;
  loop ? Square(&rods, &junctions) : Tree(&rods, &junctions);
  std::string error;
  EXPECT_TRUE(rod::RodModel::Build(rods, junctions, rod::SceneEffects(), &result->model, &error))
      << error;
  const rod::RodModel& model = result->model;
  rod::RodState state = rod::MakeInitialState(model);
  for (int s = 0; s < model.num_segments(); ++s) {
    rod::ApplyRotation(Vector3(0.05 * std::sin(s), 0.03 * std::cos(2.0 * s), 0.02),
                       &state.orientations[s]);
  }
  std::vector<rod::ConstraintBlock> blocks = rod::JointBlocks(model);
  blocks.insert(blocks.end(), extra.begin(), extra.end());
  result->ja.assign(blocks.size(), rod::Matrix6::Zero());
  result->jb.assign(blocks.size(), rod::Matrix6::Zero());
  for (int j = 0; j < model.num_joints(); ++j) {
    const rod::Joint& joint = model.joints()[j];
    rod::EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                       state.positions[joint.b], state.orientations[joint.b], nullptr,
                       &result->ja[j], &result->jb[j]);
  }
  for (size_t e = model.num_joints(); e < blocks.size(); ++e) result->ja[e](0, 1) = 1.0;
  result->w.resize(model.num_segments());
  for (int s = 0; s < model.num_segments(); ++s) {
    result->w[s] = rod::InverseMassMatrix(model.segments()[s], state.orientations[s]);
  }
  result->system.SetStructure(blocks, model, form);
  result->system.Assemble(result->ja, result->jb, result->w, 0.02);
  return result;
}

// The dense reference of a projection system, by applying it to the unit vectors (every form).
Matrix DenseOf(const LinearOperator& op) {
  Matrix dense(op.rows(), op.cols());
  Vector unit = Vector::Zero(op.cols());
  for (int c = 0; c < op.cols(); ++c) {
    unit[c] = 1.0;
    Vector column(op.rows());
    op.Apply(unit, column);
    dense.col(c) = column;
    unit[c] = 0.0;
  }
  return dense;
}

TEST(TreeLdltConformanceTest, SolvesARodTreeInEveryOperatorFormLikeTheDenseReference) {
  for (rod::OperatorForm form :
       {rod::OperatorForm::kAssembled, rod::OperatorForm::kBlocks, rod::OperatorForm::kMatrixFree}) {
    SCOPED_TRACE(rod::OperatorFormToString(form));
    auto rod_system = MakeRodSystem(/*loop=*/false, form);
    const ProjectionSystem& system = rod_system->system;
    ASSERT_FALSE(system.IsBlockTridiagonal());
    ASSERT_TRUE(rod::TreeLdltSolver::IsLoopFree(system));
    const Matrix dense = DenseOf(system);
    const Vector rhs = Vector::LinSpaced(system.rows(), -1.0, 2.0);
    const Vector reference = dense.llt().solve(rhs);
    rod::TreeLdltSolver solver;
    Vector x = Vector::Constant(system.rows(), 0.3);  // ignored
    const Vector rhs_copy = rhs;
    const SolveSummary summary =
        solver.Solve(system, rhs, {TreeLdltTraits::kMaxIterations, kRelativeTolerance, 0.0}, &x);
    ASSERT_TRUE(summary.IsConverged()) << summary.BriefReport();
    EXPECT_EQ(summary.num_iterations, 0);
    EXPECT_EQ(rhs, rhs_copy);
    const double residual = (rhs - dense * x).norm();
    EXPECT_LE(residual, kRelativeTolerance * rhs.norm() * (1 + kThresholdSlack));
    EXPECT_NEAR(summary.final_residual_norm, residual, kResidualRecomputationTolerance * rhs.norm());
    // ||x - x_ref|| <= (||r|| + ||r_ref||) / lambda_min.
    const double min_eigenvalue =
        Eigen::SelfAdjointEigenSolver<Matrix>(dense).eigenvalues().minCoeff();
    ASSERT_GT(min_eigenvalue, 0.0);
    const double bound = (residual + (rhs - dense * reference).norm()) / min_eigenvalue;
    EXPECT_LE((x - reference).norm(), bound * (1 + kThresholdSlack));
    // An exact guess changes nothing beyond round-off, and the structure is analysed once.
    Vector again = reference;
    ASSERT_TRUE(solver.Solve(system, rhs, {2, kRelativeTolerance, 0.0}, &again).IsConverged());
    EXPECT_LE((again - x).norm(), kExactGuessAgreement * x.norm());
    EXPECT_EQ(solver.num_symbolic_analyses(), 1);
    EXPECT_GT(solver.FactorizationBytes(), 36 * 8 * static_cast<size_t>(system.num_blocks()));
  }
}

TEST(TreeLdltConformanceTest, RefusesALoopOfRodsNamingItAndLeavesTheGuess) {
  for (rod::OperatorForm form : {rod::OperatorForm::kAssembled, rod::OperatorForm::kMatrixFree}) {
    SCOPED_TRACE(rod::OperatorFormToString(form));
    auto rod_system = MakeRodSystem(/*loop=*/true, form);
    const ProjectionSystem& system = rod_system->system;
    EXPECT_FALSE(rod::TreeLdltSolver::IsLoopFree(system));
    rod::TreeLdltSolver solver;
    Vector x = Vector::Constant(system.rows(), 0.25);
    const Vector before = x;
    const SolveSummary summary =
        solver.Solve(system, Vector::Ones(system.rows()), StoppingCriteria(), &x);
    EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput) << summary.BriefReport();
    EXPECT_NE(summary.message.find("loop"), std::string::npos) << summary.message;
    EXPECT_NE(summary.message.find("CHOLMOD"), std::string::npos) << summary.message;
    EXPECT_EQ(x, before);
    // The same matrix as a plain sparse operator is refused by the pattern, for the same reason.
    if (form == rod::OperatorForm::kAssembled) {
      SparseMatrixOperator sparse(*system.sparse_matrix());
      const SolveSummary from_pattern =
          solver.Solve(sparse, Vector::Ones(system.rows()), StoppingCriteria(), &x);
      EXPECT_EQ(from_pattern.termination_type, TerminationType::kInvalidInput);
      EXPECT_NE(from_pattern.message.find("loop"), std::string::npos) << from_pattern.message;
      EXPECT_FALSE(IsLoopFreeBlocks6(*system.sparse_matrix()));
      EXPECT_EQ(x, before);
    }
  }
}

TEST(TreeLdltConformanceTest, RefusesABlockThatIsNotSixRowsNamingIt) {
  rod::ConstraintBlock contact;
  contact.size = 1;
  contact.segment_a = 3;
  contact.key.kind = rod::ConstraintKind::kGroundContact;
  contact.key.first = 3;
  auto rod_system = MakeRodSystem(/*loop=*/false, rod::OperatorForm::kAssembled, {contact});
  const ProjectionSystem& system = rod_system->system;
  rod::TreeLdltSolver solver;
  Vector x = Vector::Zero(system.rows());
  const SolveSummary summary =
      solver.Solve(system, Vector::Ones(system.rows()), StoppingCriteria(), &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  const std::string expected = "block " + std::to_string(system.num_blocks() - 1) + " has 1 rows";
  EXPECT_NE(summary.message.find(expected), std::string::npos) << summary.message;
}

}  // namespace
}  // namespace warmstart::conformance
