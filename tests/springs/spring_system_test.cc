// Checks the Newton system operator: its assembled matrix equals a dense reference built entry by
// entry, it is bit-exactly symmetric and positive definite also when springs are compressed, the
// pattern is laid out once and the values filled in place, and diagonals and layout are right.
#include "springs/spring_system.h"

#include <random>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "springs/spring_kernels.h"

namespace springs {
namespace {

// The reference sums the same products in another order: a few eps of the largest entry.
constexpr double kAssemblyTolerance = 1e-13;

// A 4x3 cloth pinned at two corners, plus a spring parallel to one cloth spring and one between
// the two pinned particles (both must be handled: the first sums into the same block, the second
// touches no unknown).
SpringModel TestModel() {
  ClothOptions cloth;
  cloth.num_rows = 4;
  cloth.num_columns = 3;
  cloth.bending_stiffness = 10;
  SpringModelDescription description;
  std::string error;
  EXPECT_TRUE(MakeClothDescription(cloth, &description, &error)) << error;
  description.springs.push_back({4, 5, 77, 0.3});
  description.springs.push_back({0, 2, 55, 1.0});
  SpringModel model;
  EXPECT_TRUE(SpringModel::Build(description, &model, &error)) << error;
  return model;
}

// Positions shaken by up to 30% of the spacing, so that some springs are stretched and some
// compressed.
std::vector<Vector3> ShakenPositions(const SpringModel& model, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> shake(-0.15, 0.15);
  std::vector<Vector3> positions;
  for (const Particle& particle : model.particles()) {
    positions.push_back(particle.position + Vector3(shake(random), shake(random), shake(random)));
  }
  return positions;
}

std::vector<Matrix3> Hessians(const SpringModel& model, const std::vector<Vector3>& x) {
  std::vector<Matrix3> hessians;
  for (const Spring& s : model.springs()) {
    hessians.push_back(ProjectedSpringHessian(x[s.a], x[s.b], s.stiffness, s.rest_length));
  }
  return hessians;
}

// (mass_factor M + h^2 K) over the free particles, entry by entry.
Eigen::MatrixXd DenseReference(const SpringModel& model, const std::vector<Matrix3>& hessians,
                               double mass_factor, double h) {
  const int n = 3 * model.num_free_particles();
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  for (int p = 0; p < model.num_free_particles(); ++p) {
    a.block<3, 3>(3 * p, 3 * p).diagonal().setConstant(
        mass_factor * model.particles()[model.free_particles()[p]].mass);
  }
  for (int s = 0; s < model.num_springs(); ++s) {
    const int pa = model.free_index(model.springs()[s].a);
    const int pb = model.free_index(model.springs()[s].b);
    const Matrix3 block = h * h * hessians[s];
    if (pa >= 0) a.block<3, 3>(3 * pa, 3 * pa) += block;
    if (pb >= 0) a.block<3, 3>(3 * pb, 3 * pb) += block;
    if (pa >= 0 && pb >= 0) {
      a.block<3, 3>(3 * pa, 3 * pb) -= block;
      a.block<3, 3>(3 * pb, 3 * pa) -= block;
    }
  }
  return a;
}

TEST(SpringSystemTest, AssembledMatrixEqualsTheDenseReference) {
  const SpringModel model = TestModel();
  SpringSystem system;
  system.SetStructure(model);
  ASSERT_EQ(system.rows(), 3 * 10);
  const std::vector<Matrix3> hessians = Hessians(model, ShakenPositions(model, 1));
  system.Assemble(model, hessians, 1.05, 0.02);
  const Eigen::MatrixXd reference = DenseReference(model, hessians, 1.05, 0.02);
  const Eigen::MatrixXd assembled(*system.sparse_matrix());
  EXPECT_LT((assembled - reference).cwiseAbs().maxCoeff(),
            kAssemblyTolerance * reference.cwiseAbs().maxCoeff());
  // y = A x agrees with the dense product.
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(system.rows(), -1, 2);
  Eigen::VectorXd y(system.rows());
  system.Apply(x, y);
  EXPECT_LT((y - reference * x).norm(), kAssemblyTolerance * (reference * x).norm() * 10);
}

TEST(SpringSystemTest, MatrixIsBitExactlySymmetricAndPositiveDefiniteUnderCompression) {
  const SpringModel model = TestModel();
  SpringSystem system;
  system.SetStructure(model);
  // A large time step: h^2 k / m = 1e4, so an unprojected compressed spring would make A
  // indefinite.
  const std::vector<Vector3> x = ShakenPositions(model, 2);
  int num_compressed = 0;
  for (const Spring& s : model.springs()) num_compressed += (x[s.b] - x[s.a]).norm() < s.rest_length;
  ASSERT_GT(num_compressed, 0);
  system.Assemble(model, Hessians(model, x), 1.0, 1.0);
  const Eigen::MatrixXd a(*system.sparse_matrix());
  EXPECT_EQ(a, Eigen::MatrixXd(a.transpose()));
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(a);
  // The smallest eigenvalue is at least the smallest mass (K is positive semidefinite), up to
  // the decomposition's rounding of eps times the largest.
  EXPECT_GT(eigen.eigenvalues().minCoeff(), 1e-2 - 1e-12 * eigen.eigenvalues().maxCoeff());
}

TEST(SpringSystemTest, PatternIsLaidOutOnceAndValuesAreFilledInPlace) {
  const SpringModel model = TestModel();
  SpringSystem system;
  system.SetStructure(model);
  const warmstart::SparseMatrix& matrix = *system.sparse_matrix();
  const double* values = matrix.valuePtr();
  const int* inner = matrix.innerIndexPtr();
  const Eigen::Index nnz = matrix.nonZeros();
  EXPECT_EQ(nnz, 9 * system.num_stored_blocks());
  for (unsigned seed : {3u, 4u, 5u}) {
    system.Assemble(model, Hessians(model, ShakenPositions(model, seed)), 1.0, 0.01);
    EXPECT_EQ(matrix.valuePtr(), values);
    EXPECT_EQ(matrix.innerIndexPtr(), inner);
    EXPECT_EQ(matrix.nonZeros(), nnz);
    EXPECT_TRUE(matrix.isCompressed());
  }
}

TEST(SpringSystemTest, DiagonalsAreTheMatrixDiagonals) {
  const SpringModel model = TestModel();
  SpringSystem system;
  system.SetStructure(model);
  system.Assemble(model, Hessians(model, ShakenPositions(model, 6)), 1.0, 0.05);
  const Eigen::MatrixXd a(*system.sparse_matrix());
  warmstart::Vector diagonal;
  ASSERT_TRUE(system.Diagonal(&diagonal));
  EXPECT_EQ(diagonal, a.diagonal());
  for (int block_size : {3, 2}) {
    std::vector<warmstart::Matrix> blocks;
    ASSERT_TRUE(system.BlockDiagonal(block_size, &blocks));
    ASSERT_EQ(static_cast<int>(blocks.size()), (system.rows() + block_size - 1) / block_size);
    for (size_t b = 0; b < blocks.size(); ++b) {
      const int begin = static_cast<int>(b) * block_size;
      const int size = static_cast<int>(blocks[b].rows());
      EXPECT_EQ(blocks[b], a.block(begin, begin, size, size)) << "block " << b;
    }
  }
}

TEST(SpringSystemTest, LayoutHasOneBlockPerFreeParticleKeyedByItsIndex) {
  const SpringModel model = TestModel();
  SpringSystem system;
  system.SetStructure(model);
  const warmstart::UnknownLayout* layout = system.layout();
  ASSERT_NE(layout, nullptr);
  std::string error;
  EXPECT_TRUE(layout->IsValid(system.rows(), &error)) << error;
  ASSERT_EQ(layout->num_blocks(), model.num_free_particles());
  for (int p = 0; p < layout->num_blocks(); ++p) {
    EXPECT_EQ(layout->block_size(p), 3);
    EXPECT_EQ(layout->block_keys[p], static_cast<std::uint64_t>(model.free_particles()[p]));
  }
}

}  // namespace
}  // namespace springs
