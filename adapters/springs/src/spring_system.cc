// The backward Euler Newton system's fixed CSR pattern and in-place block assembly (see
// spring_system.h).
#include "springs/spring_system.h"

#include <algorithm>

namespace springs {

void SpringSystem::SetStructure(const SpringModel& model) {
  const int num_free = model.num_free_particles();
  num_rows_ = 3 * num_free;
  // The column blocks of each block row: the particle itself and its free spring neighbours.
  std::vector<std::vector<int>> columns(num_free);
  for (int p = 0; p < num_free; ++p) columns[p].push_back(p);
  for (const Spring& spring : model.springs()) {
    const int pa = model.free_index(spring.a), pb = model.free_index(spring.b);
    if (pa < 0 || pb < 0) continue;
    columns[pa].push_back(pb);
    columns[pb].push_back(pa);
  }
  num_stored_blocks_ = 0;
  for (std::vector<int>& row : columns) {
    std::sort(row.begin(), row.end());
    row.erase(std::unique(row.begin(), row.end()), row.end());
    num_stored_blocks_ += static_cast<int>(row.size());
  }
  auto position_of = [&](int p, int q) {
    const auto it = std::lower_bound(columns[p].begin(), columns[p].end(), q);
    return 3 * static_cast<int>(it - columns[p].begin());
  };
  diagonal_position_.resize(num_free);
  for (int p = 0; p < num_free; ++p) diagonal_position_[p] = position_of(p, p);
  position_in_row_of_a_.assign(model.num_springs(), -1);
  position_in_row_of_b_.assign(model.num_springs(), -1);
  for (int s = 0; s < model.num_springs(); ++s) {
    const int pa = model.free_index(model.springs()[s].a);
    const int pb = model.free_index(model.springs()[s].b);
    if (pa < 0 || pb < 0) continue;
    position_in_row_of_a_[s] = position_of(pa, pb);
    position_in_row_of_b_[s] = position_of(pb, pa);
  }
  std::vector<int> outer(num_rows_ + 1, 0);
  for (int p = 0; p < num_free; ++p) {
    for (int r = 0; r < 3; ++r) {
      outer[3 * p + r + 1] = outer[3 * p + r] + 3 * static_cast<int>(columns[p].size());
    }
  }
  const int nnz = outer[num_rows_];
  std::vector<int> inner(nnz);
  for (int p = 0; p < num_free; ++p) {
    for (int r = 0; r < 3; ++r) {
      int* row = inner.data() + outer[3 * p + r];
      for (size_t k = 0; k < columns[p].size(); ++k) {
        for (int c = 0; c < 3; ++c) row[3 * k + c] = 3 * columns[p][k] + c;
      }
    }
  }
  const std::vector<double> zeros(nnz, 0.0);
  matrix_ = Eigen::Map<const warmstart::SparseMatrix>(num_rows_, num_rows_, nnz, outer.data(),
                                                      inner.data(), zeros.data());
  matrix_.makeCompressed();
  diagonal_blocks_.assign(num_free, Matrix3::Zero());
  layout_.block_offsets.resize(num_free + 1);
  layout_.block_keys.resize(num_free);
  for (int p = 0; p <= num_free; ++p) layout_.block_offsets[p] = 3 * p;
  for (int p = 0; p < num_free; ++p) layout_.block_keys[p] = model.free_particles()[p];
}

void SpringSystem::Assemble(const SpringModel& model, const std::vector<Matrix3>& spring_hessians,
                            double mass_factor, double time_step_in_seconds) {
  const double h2 = time_step_in_seconds * time_step_in_seconds;
  const int num_free = model.num_free_particles();
  for (int p = 0; p < num_free; ++p) {
    diagonal_blocks_[p] =
        (mass_factor * model.particles()[model.free_particles()[p]].mass) * Matrix3::Identity();
  }
  double* values = matrix_.valuePtr();
  const int* outer = matrix_.outerIndexPtr();
  std::fill(values, values + matrix_.nonZeros(), 0.0);
  for (int s = 0; s < model.num_springs(); ++s) {
    const Spring& spring = model.springs()[s];
    const Matrix3 block = h2 * spring_hessians[s];
    const int pa = model.free_index(spring.a), pb = model.free_index(spring.b);
    if (pa >= 0) diagonal_blocks_[pa] += block;
    if (pb >= 0) diagonal_blocks_[pb] += block;
    if (position_in_row_of_a_[s] < 0) continue;
    // += : several springs may join the same pair (e.g. a user model with parallel springs).
    for (int r = 0; r < 3; ++r) {
      double* row_a = values + outer[3 * pa + r] + position_in_row_of_a_[s];
      double* row_b = values + outer[3 * pb + r] + position_in_row_of_b_[s];
      for (int c = 0; c < 3; ++c) {
        row_a[c] -= block(r, c);
        row_b[c] -= block(c, r);
      }
    }
  }
  for (int p = 0; p < num_free; ++p) {
    for (int r = 0; r < 3; ++r) {
      double* diagonal = values + outer[3 * p + r] + diagonal_position_[p];
      for (int c = 0; c < 3; ++c) diagonal[c] = diagonal_blocks_[p](r, c);
    }
  }
}

void SpringSystem::Apply(const Eigen::Ref<const warmstart::Vector>& x,
                         Eigen::Ref<warmstart::Vector> y) const {
  y.noalias() = matrix_ * x;
}

bool SpringSystem::Diagonal(warmstart::Vector* diagonal) const {
  diagonal->resize(num_rows_);
  for (size_t p = 0; p < diagonal_blocks_.size(); ++p) {
    for (int r = 0; r < 3; ++r) (*diagonal)[3 * p + r] = diagonal_blocks_[p](r, r);
  }
  return true;
}

bool SpringSystem::BlockDiagonal(int block_size, std::vector<warmstart::Matrix>* blocks) const {
  if (block_size != 3) {
    warmstart::ExtractBlockDiagonal(matrix_, block_size, blocks);
    return true;
  }
  blocks->resize(diagonal_blocks_.size());
  for (size_t p = 0; p < diagonal_blocks_.size(); ++p) (*blocks)[p] = diagonal_blocks_[p];
  return true;
}

const SpringStepContext* SpringContextOf(const warmstart::LinearOperator& op) {
  const auto* system = dynamic_cast<const SpringSystem*>(&op);
  if (system == nullptr || system->context().model == nullptr) return nullptr;
  return &system->context();
}

}  // namespace springs
