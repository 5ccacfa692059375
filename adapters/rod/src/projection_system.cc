// Block assembly of S = J M^-1 J^T + alpha_tilde into a fixed CSR pattern, and its three apply
// forms (CSR, 6x6 blocks, matrix-free).
#include "rod/projection_system.h"

#include "warmstart/enum_names.h"

#include <vector>

namespace rod {

const char* OperatorFormToString(OperatorForm form) {
  switch (form) {
    case OperatorForm::kAssembled: return "assembled";
    case OperatorForm::kBlocks: return "blocks";
    case OperatorForm::kMatrixFree: return "matrix_free";
  }
  return "unknown";
}

bool ParseOperatorForm(const std::string& name, OperatorForm* form) {
  return warmstart::ParseEnumName(
      name, {OperatorForm::kAssembled, OperatorForm::kBlocks, OperatorForm::kMatrixFree},
      OperatorFormToString, form);
}

void ProjectionSystem::Initialize(const RodModel& model, OperatorForm form) {
  form_ = form;
  num_joints_ = model.num_joints();
  const int n = num_joints_;
  joint_a_.resize(n);
  joint_b_.resize(n);
  for (int j = 0; j < n; ++j) {
    joint_a_[j] = model.joints()[j].a;
    joint_b_[j] = model.joints()[j].b;
  }
  coupled_.assign(n > 0 ? n - 1 : 0, false);
  for (int j = 0; j + 1 < n; ++j) coupled_[j] = joint_b_[j] == joint_a_[j + 1];
  diagonal_blocks_.assign(n, Matrix6::Zero());
  upper_blocks_.assign(n > 0 ? n - 1 : 0, Matrix6::Zero());
  scaled_compliance_ = Eigen::VectorXd::Zero(6 * n);
  segment_work_.assign(model.num_segments(), Vector6::Zero());

  // The pattern: every entry of the diagonal blocks and of the coupled off-diagonal blocks, stored
  // explicitly even when a value happens to be zero, so that the offsets never change.
  std::vector<Eigen::Triplet<double, int>> triplets;
  triplets.reserve(static_cast<size_t>(n) * 36 * 3);
  for (int j = 0; j < n; ++j) {
    for (int r = 0; r < 6; ++r) {
      for (int c = 0; c < 6; ++c) {
        triplets.emplace_back(6 * j + r, 6 * j + c, 0.0);
        if (j + 1 < n && coupled_[j]) {
          triplets.emplace_back(6 * j + r, 6 * (j + 1) + c, 0.0);
          triplets.emplace_back(6 * (j + 1) + c, 6 * j + r, 0.0);
        }
      }
    }
  }
  matrix_.resize(6 * n, 6 * n);
  matrix_.setFromTriplets(triplets.begin(), triplets.end());
  matrix_.makeCompressed();
  diagonal_offsets_.assign(6 * n, 0);
  lower_offsets_.assign(6 * n, -1);
  upper_offsets_.assign(6 * n, -1);
  const int* outer = matrix_.outerIndexPtr();
  for (int j = 0; j < n; ++j) {
    const bool has_lower = j > 0 && coupled_[j - 1];
    const bool has_upper = j + 1 < n && coupled_[j];
    for (int r = 0; r < 6; ++r) {
      const int row = 6 * j + r;
      int offset = outer[row];
      if (has_lower) { lower_offsets_[row] = offset; offset += 6; }
      diagonal_offsets_[row] = offset;
      offset += 6;
      if (has_upper) upper_offsets_[row] = offset;
    }
  }
}

void ProjectionSystem::Assemble(const RodModel& model, const std::vector<Matrix6>& jacobians_a,
                                const std::vector<Matrix6>& jacobians_b,
                                const std::vector<Matrix6>& inverse_masses,
                                double time_step_in_seconds) {
  jacobians_a_ = &jacobians_a;
  jacobians_b_ = &jacobians_b;
  inverse_masses_ = &inverse_masses;
  const double inverse_h2 = 1.0 / (time_step_in_seconds * time_step_in_seconds);
  const int n = num_joints_;
  for (int j = 0; j < n; ++j) {
    const Matrix6& ja = jacobians_a[j];
    const Matrix6& jb = jacobians_b[j];
    const Vector6 alpha = model.joints()[j].compliance * inverse_h2;
    scaled_compliance_.segment<6>(6 * j) = alpha;
    Matrix6& d = diagonal_blocks_[j];
    // J W, shared by the diagonal and the upper block. One product at a time: Eigen evaluates a
    // fixed-size triple product lazily, which made the assembly 2-5x slower.
    Matrix6 weighted;
    weighted.noalias() = ja * inverse_masses[joint_a_[j]];
    d.noalias() = weighted * ja.transpose();
    weighted.noalias() = jb * inverse_masses[joint_b_[j]];
    d.noalias() += weighted * jb.transpose();
    d.diagonal() += alpha;
    if (j + 1 < n) {
      if (coupled_[j]) {
        upper_blocks_[j].noalias() = weighted * jacobians_a[j + 1].transpose();
      } else {
        upper_blocks_[j].setZero();
      }
    }
  }
  if (form_ == OperatorForm::kMatrixFree) return;
  double* values = matrix_.valuePtr();
  for (int j = 0; j < n; ++j) {
    for (int r = 0; r < 6; ++r) {
      const int row = 6 * j + r;
      double* diagonal = values + diagonal_offsets_[row];
      for (int c = 0; c < 6; ++c) diagonal[c] = diagonal_blocks_[j](r, c);
      if (lower_offsets_[row] >= 0) {
        double* lower = values + lower_offsets_[row];
        for (int c = 0; c < 6; ++c) lower[c] = upper_blocks_[j - 1](c, r);
      }
      if (upper_offsets_[row] >= 0) {
        double* upper = values + upper_offsets_[row];
        for (int c = 0; c < 6; ++c) upper[c] = upper_blocks_[j](r, c);
      }
    }
  }
}

void ProjectionSystem::Apply(const Eigen::Ref<const warmstart::Vector>& x,
                             Eigen::Ref<warmstart::Vector> y) const {
  const int n = num_joints_;
  switch (form_) {
    case OperatorForm::kAssembled:
      y.noalias() = matrix_ * x;
      return;
    case OperatorForm::kBlocks:
      for (int j = 0; j < n; ++j) {
        Vector6 sum = diagonal_blocks_[j] * x.segment<6>(6 * j);
        if (j + 1 < n) sum.noalias() += upper_blocks_[j] * x.segment<6>(6 * (j + 1));
        if (j > 0) sum.noalias() += upper_blocks_[j - 1].transpose() * x.segment<6>(6 * (j - 1));
        y.segment<6>(6 * j) = sum;
      }
      return;
    case OperatorForm::kMatrixFree: {
      for (Vector6& v : segment_work_) v.setZero();
      for (int j = 0; j < n; ++j) {
        segment_work_[joint_a_[j]].noalias() += (*jacobians_a_)[j].transpose() * x.segment<6>(6 * j);
        segment_work_[joint_b_[j]].noalias() += (*jacobians_b_)[j].transpose() * x.segment<6>(6 * j);
      }
      for (size_t s = 0; s < segment_work_.size(); ++s) {
        segment_work_[s] = (*inverse_masses_)[s] * segment_work_[s];
      }
      for (int j = 0; j < n; ++j) {
        y.segment<6>(6 * j) = (*jacobians_a_)[j] * segment_work_[joint_a_[j]] +
                              (*jacobians_b_)[j] * segment_work_[joint_b_[j]] +
                              scaled_compliance_.segment<6>(6 * j).cwiseProduct(x.segment<6>(6 * j));
      }
      return;
    }
  }
}

bool ProjectionSystem::Diagonal(warmstart::Vector* diagonal) const {
  diagonal->resize(6 * num_joints_);
  for (int j = 0; j < num_joints_; ++j) {
    diagonal->segment<6>(6 * j) = diagonal_blocks_[j].diagonal();
  }
  return true;
}

bool ProjectionSystem::BlockDiagonal(int block_size,
                                     std::vector<warmstart::Matrix>* blocks) const {
  if (block_size < 1) return false;
  const int size = rows();
  auto entry = [this](int r, int c) -> double {
    const int jr = r / 6, jc = c / 6;
    if (jr == jc) return diagonal_blocks_[jr](r % 6, c % 6);
    if (jc == jr + 1) return upper_blocks_[jr](r % 6, c % 6);
    if (jr == jc + 1) return upper_blocks_[jc](c % 6, r % 6);
    return 0.0;
  };
  blocks->clear();
  for (int start = 0; start < size; start += block_size) {
    const int length = std::min(block_size, size - start);
    warmstart::Matrix block(length, length);
    for (int r = 0; r < length; ++r) {
      for (int c = 0; c < length; ++c) block(r, c) = entry(start + r, start + c);
    }
    blocks->push_back(std::move(block));
  }
  return true;
}

const warmstart::SparseMatrix* ProjectionSystem::sparse_matrix() const {
  return form_ == OperatorForm::kMatrixFree ? nullptr : &matrix_;
}

}  // namespace rod
