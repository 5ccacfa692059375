// Block assembly of S = J M^-1 J^T + alpha_tilde over any constraint blocks into a CSR pattern
// laid out once per structure, and its three apply forms (CSR, 6x6 blocks, matrix-free).
#include "rod/projection_system.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "warmstart/enum_names.h"

namespace rod {
namespace {

// Always-on check for programming errors (blocks naming segments the model does not have).
void CheckStructure(bool condition, const char* message) {
  if (!condition) {
    std::fprintf(stderr, "%s:%d: ProjectionSystem: %s\n", __FILE__, __LINE__, message);
    std::abort();
  }
}

// The Jacobian of `block` acting on its segment a (false) or b (true).
const Matrix6& JacobianOf(const std::vector<Matrix6>& jacobians_a,
                          const std::vector<Matrix6>& jacobians_b, int block, bool side_b) {
  return side_b ? jacobians_b[block] : jacobians_a[block];
}

}  // namespace

std::uint64_t ConstraintKey::Pack() const {
  constexpr std::uint64_t kIndexMask = (std::uint64_t{1} << 28) - 1;
  return (static_cast<std::uint64_t>(kind) << 60) |
         (static_cast<std::uint64_t>(feature & 0xF) << 56) |
         ((static_cast<std::uint64_t>(first) & kIndexMask) << 28) |
         (static_cast<std::uint64_t>(second) & kIndexMask);
}

ConstraintKey ConstraintKey::Unpack(std::uint64_t key) {
  constexpr std::uint64_t kIndexMask = (std::uint64_t{1} << 28) - 1;
  ConstraintKey result;
  result.kind = static_cast<ConstraintKind>(key >> 60);
  result.feature = static_cast<std::uint8_t>((key >> 56) & 0xF);
  result.first = static_cast<std::uint32_t>((key >> 28) & kIndexMask);
  result.second = static_cast<std::uint32_t>(key & kIndexMask);
  return result;
}

bool ConstraintBlock::IsBounded() const {
  for (int r = 0; r < size; ++r) {
    if (std::isfinite(lower[r]) || std::isfinite(upper[r])) return true;
  }
  return false;
}

std::vector<ConstraintBlock> JointBlocks(const RodModel& model) {
  std::vector<ConstraintBlock> blocks(model.num_joints());
  for (int j = 0; j < model.num_joints(); ++j) {
    const Joint& joint = model.joints()[j];
    ConstraintBlock& block = blocks[j];
    block.size = 6;
    block.segment_a = joint.a;
    block.segment_b = joint.b;
    block.key.kind = ConstraintKind::kJoint;
    block.key.first = static_cast<std::uint32_t>(j);
    block.compliance = joint.compliance;
  }
  return blocks;
}

void ProjectionSystem::Initialize(const RodModel& model, OperatorForm form) {
  SetStructure(JointBlocks(model), model, form);
}

void ProjectionSystem::SetStructure(const std::vector<ConstraintBlock>& blocks,
                                    const RodModel& model, OperatorForm form) {
  form_ = form;
  blocks_ = blocks;
  ++pattern_version_;
  const int num_blocks = static_cast<int>(blocks_.size());
  const int num_segments = model.num_segments();

  layout_.block_offsets.assign(num_blocks + 1, 0);
  layout_.block_keys.resize(num_blocks);
  all_six_ = true;
  has_bounds_ = false;
  for (int i = 0; i < num_blocks; ++i) {
    const ConstraintBlock& block = blocks_[i];
    CheckStructure(block.size >= 1 && block.size <= 6, "a block must have 1 to 6 rows");
    CheckStructure(block.segment_a >= 0 && block.segment_a < num_segments &&
                       block.segment_b >= -1 && block.segment_b < num_segments &&
                       block.segment_a != block.segment_b,
                   "a block names a segment the model does not have (or the same one twice)");
    layout_.block_offsets[i + 1] = layout_.block_offsets[i] + block.size;
    layout_.block_keys[i] = block.key.Pack();
    all_six_ = all_six_ && block.size == 6;
    has_bounds_ = has_bounds_ || block.IsBounded();
  }
  num_rows_ = layout_.block_offsets[num_blocks];
  block_of_row_.resize(num_rows_);
  for (int i = 0; i < num_blocks; ++i) {
    std::fill(block_of_row_.begin() + layout_.block_offsets[i],
              block_of_row_.begin() + layout_.block_offsets[i + 1], i);
  }

  // Couplings: every pair of blocks on a common movable segment (fixed segments have W = 0).
  std::vector<std::vector<std::pair<int, bool>>> blocks_of_segment(num_segments);
  for (int i = 0; i < num_blocks; ++i) {
    const ConstraintBlock& block = blocks_[i];
    if (!model.segments()[block.segment_a].fixed) {
      blocks_of_segment[block.segment_a].push_back({i, false});
    }
    if (block.segment_b >= 0 && !model.segments()[block.segment_b].fixed) {
      blocks_of_segment[block.segment_b].push_back({i, true});
    }
  }
  shared_segment_blocks_.clear();
  for (const auto& on_segment : blocks_of_segment) {
    if (on_segment.size() < 2) continue;
    std::vector<int>& group = shared_segment_blocks_.emplace_back();
    for (const auto& [block, side] : on_segment) group.push_back(block);
  }
  couplings_.clear();
  upper_couplings_.assign(num_blocks, {});
  lower_couplings_.assign(num_blocks, {});
  for (int s = 0; s < num_segments; ++s) {
    const auto& on_segment = blocks_of_segment[s];
    for (size_t p = 0; p < on_segment.size(); ++p) {
      for (size_t q = p + 1; q < on_segment.size(); ++q) {
        auto [i, side_i] = on_segment[p];
        auto [k, side_k] = on_segment[q];
        if (i > k) std::swap(i, k), std::swap(side_i, side_k);
        // Two blocks on the same two segments share both: one coupling, two terms.
        int found = -1;
        for (int c : upper_couplings_[i]) {
          if (couplings_[c].k == k) found = c;
        }
        if (found < 0) {
          found = static_cast<int>(couplings_.size());
          couplings_.push_back({i, k, 0, {0, 0}, {false, false}, {false, false}});
          upper_couplings_[i].push_back(found);
          lower_couplings_[k].push_back(found);
        }
        Coupling& coupling = couplings_[found];
        coupling.segment[coupling.num_shared] = s;
        coupling.side_of_i_is_b[coupling.num_shared] = side_i;
        coupling.side_of_k_is_b[coupling.num_shared] = side_k;
        ++coupling.num_shared;
      }
    }
  }
  auto by_k = [this](int a, int b) { return couplings_[a].k < couplings_[b].k; };
  auto by_i = [this](int a, int b) { return couplings_[a].i < couplings_[b].i; };
  block_tridiagonal_ = all_six_;
  for (int i = 0; i < num_blocks; ++i) {
    std::sort(upper_couplings_[i].begin(), upper_couplings_[i].end(), by_k);
    std::sort(lower_couplings_[i].begin(), lower_couplings_[i].end(), by_i);
    for (int c : upper_couplings_[i]) {
      block_tridiagonal_ = block_tridiagonal_ && couplings_[c].k == i + 1;
    }
  }

  diagonal_blocks_.assign(num_blocks, Matrix6::Zero());
  coupling_blocks_.assign(couplings_.size(), Matrix6::Zero());
  upper_blocks_.assign(block_tridiagonal_ && num_blocks > 0 ? num_blocks - 1 : 0, Matrix6::Zero());
  scaled_compliance_ = Eigen::VectorXd::Zero(num_rows_);
  segment_work_.assign(num_segments, Vector6::Zero());

  // The CSR pattern: every entry of the diagonal blocks and of the coupled blocks, stored
  // explicitly even when a value happens to be zero, so that the offsets never change. A row of
  // block i holds, in column order, the blocks of its earlier couplings, its diagonal block and
  // the blocks of its later couplings.
  diagonal_position_.assign(num_blocks, 0);
  coupling_position_in_i_.assign(couplings_.size(), 0);
  coupling_position_in_k_.assign(couplings_.size(), 0);
  std::vector<int> row_length(num_blocks, 0);
  for (int i = 0; i < num_blocks; ++i) {
    int position = 0;
    for (int c : lower_couplings_[i]) {
      coupling_position_in_k_[c] = position;
      position += blocks_[couplings_[c].i].size;
    }
    diagonal_position_[i] = position;
    position += blocks_[i].size;
    for (int c : upper_couplings_[i]) {
      coupling_position_in_i_[c] = position;
      position += blocks_[couplings_[c].k].size;
    }
    row_length[i] = position;
  }
  matrix_.resize(num_rows_, num_rows_);
  if (form_ == OperatorForm::kMatrixFree) {
    matrix_.data().clear();
    matrix_.makeCompressed();
    return;
  }
  std::vector<int> outer(num_rows_ + 1, 0);
  for (int i = 0; i < num_blocks; ++i) {
    for (int r = 0; r < blocks_[i].size; ++r) {
      const int row = layout_.block_offsets[i] + r;
      outer[row + 1] = outer[row] + row_length[i];
    }
  }
  const int nnz = outer[num_rows_];
  std::vector<int> inner(nnz);
  for (int i = 0; i < num_blocks; ++i) {
    for (int r = 0; r < blocks_[i].size; ++r) {
      int* columns = inner.data() + outer[layout_.block_offsets[i] + r];
      auto put_block = [&](int block, int position) {
        for (int c = 0; c < blocks_[block].size; ++c) {
          columns[position + c] = layout_.block_offsets[block] + c;
        }
      };
      for (int c : lower_couplings_[i]) put_block(couplings_[c].i, coupling_position_in_k_[c]);
      put_block(i, diagonal_position_[i]);
      for (int c : upper_couplings_[i]) put_block(couplings_[c].k, coupling_position_in_i_[c]);
    }
  }
  matrix_ = Eigen::Map<const warmstart::SparseMatrix>(num_rows_, num_rows_, nnz, outer.data(),
                                                      inner.data(),
                                                      std::vector<double>(nnz, 0.0).data());
  matrix_.makeCompressed();
  entries_finite_ = BlocksFinite();
}

void ProjectionSystem::set_block_compliance(int block, const Vector6& compliance) {
  blocks_[block].compliance = compliance;
}

void ProjectionSystem::Assemble(const std::vector<Matrix6>& jacobians_a,
                                const std::vector<Matrix6>& jacobians_b,
                                const std::vector<Matrix6>& inverse_masses,
                                double time_step_in_seconds) {
  AssembleFrom(0, jacobians_a, jacobians_b, inverse_masses, time_step_in_seconds);
  entries_finite_ = BlocksFinite();
  assembled_version_ = pattern_version_;
  assembled_h_ = time_step_in_seconds;
  assembled_inverse_masses_ = &inverse_masses;
}

void ProjectionSystem::ReassembleFrom(int first_block, const std::vector<Matrix6>& jacobians_a,
                                      const std::vector<Matrix6>& jacobians_b,
                                      const std::vector<Matrix6>& inverse_masses,
                                      double time_step_in_seconds) {
  // The blocks before first_block keep their values only if the last full assembly was of this
  // structure, with these masses and this h, and was finite (a non-finite one is redone whole so
  // that entries_finite_ describes every block).
  if (assembled_version_ != pattern_version_ || !entries_finite_ ||
      assembled_h_ != time_step_in_seconds || assembled_inverse_masses_ != &inverse_masses ||
      first_block <= 0 || first_block > num_blocks()) {
    Assemble(jacobians_a, jacobians_b, inverse_masses, time_step_in_seconds);
    return;
  }
  AssembleFrom(first_block, jacobians_a, jacobians_b, inverse_masses, time_step_in_seconds);
  entries_finite_ = BlocksFinite(first_block);
}

void ProjectionSystem::AssembleFrom(int first_block, const std::vector<Matrix6>& jacobians_a,
                                    const std::vector<Matrix6>& jacobians_b,
                                    const std::vector<Matrix6>& inverse_masses,
                                    double time_step_in_seconds) {
  jacobians_a_ = &jacobians_a;
  jacobians_b_ = &jacobians_b;
  inverse_masses_ = &inverse_masses;
  const double inverse_h2 = 1.0 / (time_step_in_seconds * time_step_in_seconds);
  const int num_blocks = static_cast<int>(blocks_.size());
  Matrix6 weighted;
  for (int i = first_block; i < num_blocks; ++i) {
    const ConstraintBlock& block = blocks_[i];
    const Vector6 alpha = block.compliance * inverse_h2;
    for (int r = 0; r < block.size; ++r) scaled_compliance_[layout_.block_offsets[i] + r] = alpha[r];
    Matrix6& d = diagonal_blocks_[i];
    // J W, one product at a time: Eigen evaluates a fixed-size triple product lazily, which
    // made the assembly 2-5x slower. Both sides are computed even for a fixed segment (W = 0),
    // so a joint's block is the same sum whichever of its segments is fixed.
    const Matrix6& ja = jacobians_a[i];
    weighted.noalias() = ja * inverse_masses[block.segment_a];
    d.noalias() = weighted * ja.transpose();
    if (block.segment_b >= 0) {
      const Matrix6& jb = jacobians_b[i];
      weighted.noalias() = jb * inverse_masses[block.segment_b];
      d.noalias() += weighted * jb.transpose();
    }
    // Scalar loops over a block's rows: GCC 12 warns about Eigen's dynamic-size packets on
    // 6-vectors (-Warray-bounds false positives), and the blocks are tiny.
    for (int r = 0; r < block.size; ++r) d(r, r) += alpha[r];
  }
  // A coupling has i < k: it changes with block k.
  for (size_t c = 0; c < couplings_.size(); ++c) {
    const Coupling& coupling = couplings_[c];
    if (coupling.k < first_block) continue;
    Matrix6& u = coupling_blocks_[c];
    for (int t = 0; t < coupling.num_shared; ++t) {
      weighted.noalias() = JacobianOf(jacobians_a, jacobians_b, coupling.i,
                                      coupling.side_of_i_is_b[t]) *
                           inverse_masses[coupling.segment[t]];
      const Matrix6& jk =
          JacobianOf(jacobians_a, jacobians_b, coupling.k, coupling.side_of_k_is_b[t]);
      if (t == 0) {
        u.noalias() = weighted * jk.transpose();
      } else {
        u.noalias() += weighted * jk.transpose();
      }
    }
  }
  if (block_tridiagonal_) {
    for (Matrix6& u : upper_blocks_) u.setZero();
    for (size_t c = 0; c < couplings_.size(); ++c) {
      upper_blocks_[couplings_[c].i] = coupling_blocks_[c];
    }
  }
  if (form_ == OperatorForm::kMatrixFree) return;
  double* values = matrix_.valuePtr();
  const int* outer = matrix_.outerIndexPtr();
  for (int i = 0; i < num_blocks; ++i) {
    const int size = blocks_[i].size;
    const bool refilled = i >= first_block;
    for (int r = 0; r < size; ++r) {
      double* row = values + outer[layout_.block_offsets[i] + r];
      if (refilled) {
        double* diagonal = row + diagonal_position_[i];
        for (int c = 0; c < size; ++c) diagonal[c] = diagonal_blocks_[i](r, c);
        // Every lower coupling of a refilled block has k = i >= first_block.
        for (int p : lower_couplings_[i]) {
          double* lower = row + coupling_position_in_k_[p];
          const int size_i = blocks_[couplings_[p].i].size;
          for (int c = 0; c < size_i; ++c) lower[c] = coupling_blocks_[p](c, r);
        }
      }
      for (int p : upper_couplings_[i]) {
        if (couplings_[p].k < first_block) continue;
        double* upper = row + coupling_position_in_i_[p];
        const int size_k = blocks_[couplings_[p].k].size;
        for (int c = 0; c < size_k; ++c) upper[c] = coupling_blocks_[p](r, c);
      }
    }
  }
}

void ProjectionSystem::Apply(const Eigen::Ref<const warmstart::Vector>& x,
                             Eigen::Ref<warmstart::Vector> y) const {
  const int num_blocks = static_cast<int>(blocks_.size());
  const std::vector<int>& offsets = layout_.block_offsets;
  // A block's unknowns as a 6-vector (zero-padded beyond its size).
  auto unknowns = [&](int block) -> Vector6 {
    Vector6 padded = Vector6::Zero();
    for (int r = 0; r < blocks_[block].size; ++r) padded[r] = x[offsets[block] + r];
    return padded;
  };
  switch (form_) {
    case OperatorForm::kAssembled:
      y.noalias() = matrix_ * x;
      return;
    case OperatorForm::kBlocks:
      if (all_six_) {
        for (int i = 0; i < num_blocks; ++i) {
          Vector6 sum = diagonal_blocks_[i] * x.segment<6>(6 * i);
          for (int c : upper_couplings_[i]) {
            sum.noalias() += coupling_blocks_[c] * x.segment<6>(6 * couplings_[c].k);
          }
          for (int c : lower_couplings_[i]) {
            sum.noalias() += coupling_blocks_[c].transpose() * x.segment<6>(6 * couplings_[c].i);
          }
          y.segment<6>(6 * i) = sum;
        }
        return;
      }
      for (int i = 0; i < num_blocks; ++i) {
        Vector6 sum = diagonal_blocks_[i] * unknowns(i);
        for (int c : upper_couplings_[i]) {
          sum.noalias() += coupling_blocks_[c] * unknowns(couplings_[c].k);
        }
        for (int c : lower_couplings_[i]) {
          sum.noalias() += coupling_blocks_[c].transpose() * unknowns(couplings_[c].i);
        }
        for (int r = 0; r < blocks_[i].size; ++r) y[offsets[i] + r] = sum[r];
      }
      return;
    case OperatorForm::kMatrixFree: {
      for (Vector6& v : segment_work_) v.setZero();
      for (int i = 0; i < num_blocks; ++i) {
        const ConstraintBlock& block = blocks_[i];
        if (all_six_) {
          // The chain's expressions as they are (a copy into a padded vector may change how
          // Eigen vectorises the product, and with it the rounding).
          segment_work_[block.segment_a].noalias() +=
              (*jacobians_a_)[i].transpose() * x.segment<6>(6 * i);
          if (block.segment_b >= 0) {
            segment_work_[block.segment_b].noalias() +=
                (*jacobians_b_)[i].transpose() * x.segment<6>(6 * i);
          }
          continue;
        }
        const Vector6 xi = unknowns(i);
        segment_work_[block.segment_a].noalias() += (*jacobians_a_)[i].transpose() * xi;
        if (block.segment_b >= 0) {
          segment_work_[block.segment_b].noalias() += (*jacobians_b_)[i].transpose() * xi;
        }
      }
      for (size_t s = 0; s < segment_work_.size(); ++s) {
        segment_work_[s] = (*inverse_masses_)[s] * segment_work_[s];
      }
      for (int i = 0; i < num_blocks; ++i) {
        const ConstraintBlock& block = blocks_[i];
        const int size = block.size;
        if (all_six_ && block.segment_b >= 0) {
          y.segment<6>(6 * i) =
              (*jacobians_a_)[i] * segment_work_[block.segment_a] +
              (*jacobians_b_)[i] * segment_work_[block.segment_b] +
              scaled_compliance_.segment<6>(6 * i).cwiseProduct(x.segment<6>(6 * i));
          continue;
        }
        Vector6 sum = (*jacobians_a_)[i] * segment_work_[block.segment_a];
        if (block.segment_b >= 0) {
          sum.noalias() += (*jacobians_b_)[i] * segment_work_[block.segment_b];
        }
        for (int r = 0; r < size; ++r) {
          y[offsets[i] + r] = sum[r] + scaled_compliance_[offsets[i] + r] * x[offsets[i] + r];
        }
      }
      return;
    }
  }
}

bool ProjectionSystem::Diagonal(warmstart::Vector* diagonal) const {
  diagonal->resize(num_rows_);
  for (int i = 0; i < num_blocks(); ++i) {
    for (int r = 0; r < blocks_[i].size; ++r) {
      (*diagonal)[layout_.block_offsets[i] + r] = diagonal_blocks_[i](r, r);
    }
  }
  return true;
}

int ProjectionSystem::FindCoupling(int i, int k) const {
  if (i > k) std::swap(i, k);
  for (int c : upper_couplings_[i]) {
    if (couplings_[c].k == k) return c;
  }
  return -1;
}

double ProjectionSystem::Entry(int row, int col) const {
  const int i = block_of_row_[row], k = block_of_row_[col];
  const int r = row - layout_.block_offsets[i], c = col - layout_.block_offsets[k];
  if (i == k) return diagonal_blocks_[i](r, c);
  const int coupling = FindCoupling(i, k);
  if (coupling < 0) return 0.0;
  return i < k ? coupling_blocks_[coupling](r, c) : coupling_blocks_[coupling](c, r);
}

bool ProjectionSystem::BlockDiagonal(int block_size,
                                     std::vector<warmstart::Matrix>* blocks) const {
  if (block_size < 1) return false;
  blocks->clear();
  for (int start = 0; start < num_rows_; start += block_size) {
    const int length = std::min(block_size, num_rows_ - start);
    warmstart::Matrix block(length, length);
    for (int r = 0; r < length; ++r) {
      for (int c = 0; c < length; ++c) block(r, c) = Entry(start + r, start + c);
    }
    blocks->push_back(std::move(block));
  }
  return true;
}

const warmstart::SparseMatrix* ProjectionSystem::sparse_matrix() const {
  return form_ == OperatorForm::kMatrixFree ? nullptr : &matrix_;
}

bool ProjectionSystem::AllEntriesFinite() const { return entries_finite_; }

bool ProjectionSystem::BlocksFinite(int first_block) const {
  for (size_t i = first_block; i < diagonal_blocks_.size(); ++i) {
    if (!diagonal_blocks_[i].allFinite()) return false;
  }
  for (size_t c = 0; c < coupling_blocks_.size(); ++c) {
    if (couplings_[c].k >= first_block && !coupling_blocks_[c].allFinite()) return false;
  }
  const int first_row = first_block < num_blocks() ? layout_.block_offsets[first_block] : num_rows_;
  return scaled_compliance_.tail(num_rows_ - first_row).allFinite();
}

void ProjectionSystem::CorrectionBounds(const warmstart::Vector& multipliers,
                                        warmstart::Bounds* bounds) const {
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  bounds->lower.setConstant(num_rows_, -kInfinity);
  bounds->upper.setConstant(num_rows_, kInfinity);
  for (int i = 0; i < num_blocks(); ++i) {
    const ConstraintBlock& block = blocks_[i];
    for (int r = 0; r < block.size; ++r) {
      const int row = layout_.block_offsets[i] + r;
      if (std::isfinite(block.lower[r])) bounds->lower[row] = block.lower[r] - multipliers[row];
      if (std::isfinite(block.upper[r])) bounds->upper[row] = block.upper[r] - multipliers[row];
    }
  }
}

}  // namespace rod
