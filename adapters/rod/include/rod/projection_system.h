// The projection system S dlambda = b of one XPBD outer iteration, S = J M^-1 J^T + alpha_tilde,
// as a warmstart::LinearOperator: 6x6 blocks, a CSR matrix with a fixed sparsity pattern, and a
// matrix-free form that applies J, M^-1 and J^T without forming S.
//
// Design note. Joints are ordered so that only consecutive joints can share a segment, so S is
// block tridiagonal: diagonal blocks D_j = J_ja W_a J_ja^T + J_jb W_b J_jb^T + alpha_tilde_j and
// upper blocks U_j = S_{j,j+1} = J_jb W_b J_{j+1,a}^T when joint j's b is joint j+1's a (zero
// between rods). The CSR pattern is built once (Initialize); Assemble writes the block values into
// it through precomputed offsets. Sparse-sparse products and setFromTriplets are never used in
// the step: they cost 10-70x the block computation (performance_notes.md).
#pragma once

#include <vector>

#include "rod/rod_model.h"
#include "warmstart/linear_operator.h"

namespace rod {

/// How the operator applies itself and what it exposes to solvers.
enum class OperatorForm {
  kAssembled,   ///< CSR matrix (Eigen SpMV); exposes sparse_matrix(). Needed by Gauss-Seidel,
                ///< incomplete Cholesky and CHOLMOD.
  kBlocks,      ///< Block-tridiagonal 6x6 SpMV; also exposes sparse_matrix().
  kMatrixFree,  ///< y = J (M^-1 (J^T x)) + alpha_tilde x; exposes no matrix (only diagonals).
};
const char* OperatorFormToString(OperatorForm form);
bool ParseOperatorForm(const std::string& name, OperatorForm* form);

class ProjectionSystem final : public warmstart::LinearOperator {
 public:
  /// Builds the block structure and the CSR pattern for the model's joints (allocates).
  void Initialize(const RodModel& model, OperatorForm form);

  /// Fills the blocks (and, unless matrix-free, the CSR values) from per-joint Jacobians,
  /// per-segment inverse masses and the time step h (alpha_tilde = alpha / h^2). The vectors are
  /// referenced by the matrix-free apply and must outlive the following solves. Does not
  /// allocate.
  void Assemble(const RodModel& model, const std::vector<Matrix6>& jacobians_a,
                const std::vector<Matrix6>& jacobians_b,
                const std::vector<Matrix6>& inverse_masses, double time_step_in_seconds);

  int rows() const override { return 6 * num_joints_; }
  int cols() const override { return 6 * num_joints_; }
  void Apply(const Eigen::Ref<const warmstart::Vector>& x,
             Eigen::Ref<warmstart::Vector> y) const override;
  bool Diagonal(warmstart::Vector* diagonal) const override;
  bool BlockDiagonal(int block_size, std::vector<warmstart::Matrix>* blocks) const override;
  const warmstart::SparseMatrix* sparse_matrix() const override;

  OperatorForm form() const { return form_; }
  int num_joints() const { return num_joints_; }
  /// D_j, the diagonal 6x6 blocks.
  const std::vector<Matrix6>& diagonal_blocks() const { return diagonal_blocks_; }
  /// U_j = S_{j,j+1} (num_joints - 1 of them; zero where joints do not share a segment).
  const std::vector<Matrix6>& upper_blocks() const { return upper_blocks_; }
  /// alpha_tilde per row (6 per joint).
  const Eigen::VectorXd& scaled_compliance() const { return scaled_compliance_; }

 private:
  OperatorForm form_ = OperatorForm::kAssembled;
  int num_joints_ = 0;
  std::vector<int> joint_a_, joint_b_;
  std::vector<bool> coupled_;  // joint j and j+1 share segment b_j == a_{j+1}
  std::vector<Matrix6> diagonal_blocks_, upper_blocks_;
  Eigen::VectorXd scaled_compliance_;
  warmstart::SparseMatrix matrix_;
  // CSR offset of the first entry of (block row j, block column k) in each of the 6 rows.
  std::vector<int> diagonal_offsets_, upper_offsets_, lower_offsets_;
  // Matrix-free apply: referenced data and scratch (per segment 6-vectors).
  const std::vector<Matrix6>* jacobians_a_ = nullptr;
  const std::vector<Matrix6>* jacobians_b_ = nullptr;
  const std::vector<Matrix6>* inverse_masses_ = nullptr;
  mutable std::vector<Vector6> segment_work_;
};

}  // namespace rod
