// Unit tests of the block-sparse Cholesky solver: agreement with CHOLMOD under every partition
// (uniform, a layout of mixed 1- to 8-row blocks), reuse of the symbolic analysis and of the
// factorisation, and a non-SPD matrix refused with its failing block named.
#include "warmstart/block_cholesky_solver.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "warmstart/cholmod_solver.h"
#include "warmstart/test_problems.h"

namespace warmstart {
namespace {

// Two backward-stable factorisations of the same matrix: their solutions differ by about the
// condition number (~1e7 for the rigid-body systems) times eps; 1e-9 relative leaves a margin of
// about 100 over that.
constexpr double kAgreement = 1e-9;
// The residual test of the solves: what a direct solve reaches on these systems.
const StoppingCriteria kDirect{0, 1e-10, 0.0};

// A sparse operator that also says how its unknowns group (as a rod's projection system does).
class LayoutOperator final : public LinearOperator {
 public:
  LayoutOperator(const SparseMatrix& matrix, UnknownLayout layout)
      : matrix_(matrix), layout_(std::move(layout)) {}
  int rows() const override { return static_cast<int>(matrix_.rows()); }
  int cols() const override { return static_cast<int>(matrix_.cols()); }
  void Apply(const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> y) const override {
    y.noalias() = matrix_ * x;
  }
  const SparseMatrix* sparse_matrix() const override { return &matrix_; }
  const UnknownLayout* layout() const override { return &layout_; }

 private:
  const SparseMatrix& matrix_;
  UnknownLayout layout_;
};

// Blocks of the given sizes, repeated until n rows are covered (the last one cut short).
UnknownLayout MakeLayout(int n, const std::vector<int>& sizes) {
  UnknownLayout layout;
  layout.block_offsets.push_back(0);
  for (int b = 0; layout.block_offsets.back() < n; ++b) {
    const int size = sizes[b % sizes.size()];
    layout.block_offsets.push_back(std::min(n, layout.block_offsets.back() + size));
    layout.block_keys.push_back(static_cast<std::uint64_t>(b));
  }
  return layout;
}

Vector SolveWithCholmod(const LinearOperator& op, const Vector& rhs) {
  CholmodSolver cholmod;
  Vector x;
  EXPECT_TRUE(cholmod.Solve(op, rhs, kDirect, &x).IsConverged());
  return x;
}

TEST(BlockCholeskySolverTest, EqualsCholmodOnRigidBodyLoopsUnderEveryPartition) {
  // A tree of rigid bodies closed into loops (fill-in), 6x6 blocks of the rod's conditioning.
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem(
      {.num_joints = 40, .seed = 7, .branching = 3, .close_loop = true});
  const int n = static_cast<int>(matrix.rows());
  const Vector rhs = Vector::LinSpaced(n, -1.0, 2.0);
  SparseMatrixOperator plain(matrix);
  const Vector reference = SolveWithCholmod(plain, rhs);
  for (int block_size : {6, 4, 1}) {
    SCOPED_TRACE("uniform blocks of " + std::to_string(block_size));
    BlockCholeskySolver solver({.block_size = block_size});
    Vector x;
    const SolveSummary summary = solver.Solve(plain, rhs, kDirect, &x);
    ASSERT_TRUE(summary.IsConverged()) << summary.BriefReport();
    EXPECT_EQ(summary.solver, "block_cholesky");
    EXPECT_LE((x - reference).norm(), kAgreement * reference.norm());
    EXPECT_GT(solver.factorization()->factor_nonzeros, 0.0);
  }
  // A layout of 1-, 6- and 8-row blocks (the 8-row ones split into 6 + 2), cutting across the
  // matrix's own 6x6 blocks.
  const LayoutOperator mixed(matrix, MakeLayout(n, {6, 1, 8, 1, 1, 6, 3}));
  BlockCholeskySolver solver;
  Vector x;
  const SolveSummary summary = solver.Solve(mixed, rhs, kDirect, &x);
  ASSERT_TRUE(summary.IsConverged()) << summary.BriefReport();
  EXPECT_LE((x - reference).norm(), kAgreement * reference.norm());
}

TEST(BlockCholeskySolverTest, SymbolicAnalysisIsReusedWhileThePatternRepeats) {
  const testing::ChainSystemSequence sequence({.num_joints = 40});
  BlockCholeskySolver solver;
  SparseMatrix matrix;
  Vector rhs, x;
  for (int k = 0; k < 5; ++k) {
    sequence.System(k, &matrix, &rhs);
    SparseMatrixOperator op(matrix);
    ASSERT_TRUE(solver.Solve(op, rhs, kDirect, &x).IsConverged());
    EXPECT_LE((x - SolveWithCholmod(op, rhs)).norm(), kAgreement * x.norm());
  }
  EXPECT_EQ(solver.factorization()->num_symbolic_analyses, 1);
  EXPECT_EQ(solver.factorization()->num_numeric_factorizations, 5);
  EXPECT_EQ(solver.factorization()->num_reused_factorizations, 0);
  // The same matrix again (only the right-hand side changes): no factorisation.
  SparseMatrixOperator op(matrix);
  ASSERT_TRUE(solver.Solve(op, Vector(2.0 * rhs), kDirect, &x).IsConverged());
  EXPECT_EQ(solver.factorization()->num_numeric_factorizations, 5);
  EXPECT_EQ(solver.factorization()->num_reused_factorizations, 1);
  EXPECT_GT(solver.factorization()->analysis_seconds, 0.0);
  EXPECT_GT(solver.factorization()->factorization_seconds, 0.0);
  EXPECT_GT(solver.FactorizationBytes(), 0u);

  // Another pattern, and the same pattern under another partition: new analyses.
  const SparseMatrix other = testing::MakeRigidBodyChainSystem({.num_joints = 41});
  SparseMatrixOperator other_op(other);
  ASSERT_TRUE(solver.Solve(other_op, Vector::Ones(other.rows()), kDirect, &x).IsConverged());
  EXPECT_EQ(solver.factorization()->num_symbolic_analyses, 2);
  const LayoutOperator repartitioned(other, MakeLayout(static_cast<int>(other.rows()), {3}));
  ASSERT_TRUE(solver.Solve(repartitioned, Vector::Ones(other.rows()), kDirect, &x).IsConverged());
  EXPECT_EQ(solver.factorization()->num_symbolic_analyses, 3);

  BlockCholeskySolver no_reuse({.reuse_symbolic_analysis = false});
  for (int k = 0; k < 2; ++k) ASSERT_TRUE(no_reuse.Solve(op, rhs, kDirect, &x).IsConverged());
  EXPECT_EQ(no_reuse.factorization()->num_symbolic_analyses, 2);
}

TEST(BlockCholeskySolverTest, NonPositiveDefinitePivotIsRefusedNamingTheBlock) {
  SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 10, .seed = 3});
  // Row 26 belongs to block 4 (rows 24..29): its Schur complement pivot has a negative diagonal
  // entry whatever the elimination order, and every block eliminated before it stays SPD.
  matrix.coeffRef(26, 26) = -matrix.coeff(26, 26);
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::Ones(matrix.rows());
  Vector x = Vector::Constant(matrix.rows(), 0.25);
  const Vector before = x;
  BlockCholeskySolver solver;
  SolveSummary summary = solver.Solve(op, rhs, kDirect, &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kNumericalFailure);
  EXPECT_NE(summary.message.find("not positive definite"), std::string::npos) << summary.message;
  EXPECT_NE(summary.message.find("block 4 (rows 24..29"), std::string::npos) << summary.message;
  EXPECT_EQ(x, before);
  // Through a layout, the layout's block is named too: blocks of 2 rows, row 26 in block 13.
  const LayoutOperator pairs(matrix, MakeLayout(static_cast<int>(matrix.rows()), {2}));
  BlockCholeskySolver unmerged({.merge_alike_blocks = false});
  summary = unmerged.Solve(pairs, rhs, kDirect, &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kNumericalFailure);
  EXPECT_NE(summary.message.find("rows 26..27"), std::string::npos) << summary.message;
  EXPECT_NE(summary.message.find("layout block 13"), std::string::npos) << summary.message;
  EXPECT_EQ(x, before);
  // A failed factorisation is never reused: the same matrix fails again.
  summary = unmerged.Solve(pairs, rhs, kDirect, &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kNumericalFailure);
  EXPECT_EQ(unmerged.factorization()->num_reused_factorizations, 0);
  // Merged (the default), the three pairs of the joint are one block, and all three are named.
  summary = solver.Solve(pairs, rhs, kDirect, &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kNumericalFailure);
  EXPECT_NE(summary.message.find("rows 24..29"), std::string::npos) << summary.message;
  EXPECT_NE(summary.message.find("layout blocks 12..14"), std::string::npos) << summary.message;
  EXPECT_EQ(x, before);
}

TEST(BlockCholeskySolverTest, BlocksWithTheSameCouplingsAreMergedWithoutFill) {
  // Rigid-body loops of dense 6x6 blocks under a layout of 1-row blocks (as a contact's normal
  // and friction rows come): the six rows of each joint couple to the same joints, so the merge
  // gives back the 6-row partition, with its factor exactly (same fill, same solution up to
  // round-off) and less storage than the 1-row blocks padded to 6x6 each.
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem(
      {.num_joints = 30, .seed = 5, .branching = 3, .close_loop = true});
  const int n = static_cast<int>(matrix.rows());
  const Vector rhs = Vector::LinSpaced(n, 1.0, -1.0);
  SparseMatrixOperator plain(matrix);
  const Vector reference = SolveWithCholmod(plain, rhs);
  BlockCholeskySolver six;
  Vector x;
  ASSERT_TRUE(six.Solve(plain, rhs, kDirect, &x).IsConverged());
  EXPECT_EQ(six.partition_blocks(), n / 6);

  const LayoutOperator rows(matrix, MakeLayout(n, {1}));
  BlockCholeskySolver merged;
  EXPECT_EQ(merged.partition_blocks(), -1);
  ASSERT_TRUE(merged.Solve(rows, rhs, kDirect, &x).IsConverged());
  EXPECT_LE((x - reference).norm(), kAgreement * reference.norm());
  EXPECT_EQ(merged.partition_blocks(), n / 6);
  EXPECT_EQ(merged.factorization()->factor_nonzeros, six.factorization()->factor_nonzeros);

  BlockCholeskySolver unmerged({.merge_alike_blocks = false});
  ASSERT_TRUE(unmerged.Solve(rows, rhs, kDirect, &x).IsConverged());
  EXPECT_LE((x - reference).norm(), kAgreement * reference.norm());
  EXPECT_EQ(unmerged.partition_blocks(), n);
  EXPECT_LT(merged.FactorizationBytes(), unmerged.FactorizationBytes());

  // The analysis is kept while the layout and the pattern repeat (it compares the layout's
  // partition, not the merged one).
  ASSERT_TRUE(merged.Solve(rows, Vector(2.0 * rhs), kDirect, &x).IsConverged());
  EXPECT_EQ(merged.factorization()->num_symbolic_analyses, 1);

  // Rows that couple to different neighbours are not merged: a scalar tridiagonal matrix (each
  // row couples to the row before and the row after it) keeps its 1-row blocks.
  const int m = 20;
  SparseMatrix laplacian(m, m);
  std::vector<Eigen::Triplet<double>> entries;
  for (int i = 0; i < m; ++i) {
    entries.emplace_back(i, i, 2.0);
    if (i > 0) entries.emplace_back(i, i - 1, -1.0);
    if (i + 1 < m) entries.emplace_back(i, i + 1, -1.0);
  }
  laplacian.setFromTriplets(entries.begin(), entries.end());
  laplacian.makeCompressed();
  const LayoutOperator chain(laplacian, MakeLayout(m, {1}));
  const Vector ones = Vector::Ones(m);
  SparseMatrixOperator chain_plain(laplacian);
  ASSERT_TRUE(merged.Solve(chain, ones, kDirect, &x).IsConverged());
  EXPECT_LE((x - SolveWithCholmod(chain_plain, ones)).norm(), kAgreement * x.norm());
  EXPECT_EQ(merged.partition_blocks(), m);
}

TEST(BlockCholeskySolverTest, BadOptionsLayoutsAndNonFiniteEntriesAreRefused) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 3});
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::Ones(matrix.rows());
  Vector x = Vector::Zero(matrix.rows());
  BlockCholeskySolver too_wide({.block_size = 7});
  SolveSummary summary = too_wide.Solve(op, rhs, kDirect, &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("block_size"), std::string::npos) << summary.message;

  // A layout that does not cover the rows: refused, whatever was analysed before.
  BlockCholeskySolver solver;
  ASSERT_TRUE(solver.Solve(op, rhs, kDirect, &x).IsConverged());
  UnknownLayout short_layout = MakeLayout(static_cast<int>(matrix.rows()), {6});
  short_layout.block_offsets.back() -= 1;
  const LayoutOperator short_op(matrix, short_layout);
  const Vector before = x;
  summary = solver.Solve(short_op, rhs, kDirect, &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("layout"), std::string::npos) << summary.message;
  EXPECT_EQ(x, before);
  x.setZero();

  SparseMatrix bad = matrix;
  bad.valuePtr()[3] = std::numeric_limits<double>::quiet_NaN();
  SparseMatrixOperator bad_op(bad);
  summary = BlockCholeskySolver().Solve(bad_op, rhs, kDirect, &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("matrix"), std::string::npos) << summary.message;
  EXPECT_TRUE(x.isZero(0.0));
}

}  // namespace
}  // namespace warmstart
