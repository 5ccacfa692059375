// Block-sparse left-looking Cholesky with 6x6 dense kernels, ordered by AMD on the block graph
// (through CHOLMOD's analysis of the block pattern); see the design note in the header.
#include "warmstart/block_cholesky_solver.h"

#include <cholmod.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <vector>

#include "internal/solve_checks.h"

namespace warmstart {
namespace {

constexpr int kBlock = 6;  // rows of every stored (padded) block
constexpr int kBlockEntries = kBlock * kBlock;
constexpr int kMaxRefinements = 10;

using Matrix6 = Eigen::Matrix<double, kBlock, kBlock>;
using Vector6 = Eigen::Matrix<double, kBlock, 1>;
using AlignedBlocks = std::vector<Matrix6, Eigen::aligned_allocator<Matrix6>>;

// In-place Cholesky of the lower triangle of a 6x6 block: on success its lower triangle holds L
// with L L^T = the block (the upper triangle is left as it was, never read). False if a pivot is
// not positive or not finite (the block is not positive definite, or overflowed).
bool FactorPivotInPlace(Matrix6* block) {
  Matrix6& a = *block;
  for (int c = 0; c < kBlock; ++c) {
    double pivot = a(c, c);
    for (int t = 0; t < c; ++t) pivot -= a(c, t) * a(c, t);
    if (!(pivot > 0.0) || !std::isfinite(pivot)) return false;
    const double root = std::sqrt(pivot);
    a(c, c) = root;
    for (int r = c + 1; r < kBlock; ++r) {
      double value = a(r, c);
      for (int t = 0; t < c; ++t) value -= a(r, t) * a(c, t);
      a(r, c) = value / root;
    }
  }
  return true;
}

// target(0:rows, 0:cols) -= a(0:rows, 0:inner) b(0:cols, 0:inner)^T: the update of the
// left-looking factorisation restricted to the blocks' true sizes (their padding is zero off the
// pivots), so that a 1-row block costs 1/6 of a 6-row one instead of the same.
void SubtractProduct(const Matrix6& a, const Matrix6& b, int rows, int cols, int inner,
                     Matrix6* target) {
  for (int c = 0; c < cols; ++c) {
    for (int r = 0; r < rows; ++r) {
      double sum = 0.0;
      for (int t = 0; t < inner; ++t) sum += a(r, t) * b(c, t);
      (*target)(r, c) -= sum;
    }
  }
}

}  // namespace

bool BlockCholeskyOptions::IsValid(std::string* error) const {
  if (block_size < 1 || block_size > kBlock) {
    *error = "block_size: value " + std::to_string(block_size) + " is out of range [1, 6]";
    return false;
  }
  if (max_num_refinements < 0 || max_num_refinements > kMaxRefinements) {
    *error = "max_num_refinements: value " + std::to_string(max_num_refinements) +
             " is out of range [0, 10]";
    return false;
  }
  return true;
}

struct BlockCholeskySolver::Impl {
  // The partition the analysis was made for: block b has rows offsets[b] .. offsets[b + 1] of
  // the matrix; layout_block[b] .. layout_block_last[b] are the layout blocks it comes from (-1
  // without a layout). piece_offsets is the partition before merge_alike_blocks (what
  // PartitionMatches compares; with the pattern it determines the merged one).
  std::vector<int> offsets, layout_block, layout_block_last, piece_offsets;
  bool from_layout = false;
  internal::SparsityPattern pattern;
  bool analysed = false;
  // Ordering: permutation[p] = the block eliminated at step p; position is its inverse.
  std::vector<int> permutation, position;
  std::vector<int> position_size;  // rows of the block eliminated at each step
  // L by block columns in elimination order: column p holds rows row_index[first[p] ..
  // first[p + 1]), ascending, the first being p itself (the pivot); values[q] is block q.
  std::vector<int> first, row_index;
  AlignedBlocks values;
  // Per column, the CSR entries gathered into it: gather_source are indices into the CSR values,
  // gather_target = (slot within the column) * 36 + local row + 6 * local column.
  std::vector<int> gather_first, gather_source, gather_target;
  // Workspace of the left-looking factorisation: slot of a row in the current column; per row,
  // the list of earlier columns whose next row it is (head), linked through link; per column the
  // position of its next row to use (next).
  std::vector<int> slot, head, link, next;
  Vector padded;  // the right-hand side in elimination order, padded to 6 rows per block
  Vector residual, correction, solution;
  std::vector<double> factored_values;  // values of the factorised matrix (reuse), or empty
  bool factor_valid = false;
  FactorizationStatistics statistics;
  double factor_blocks = -1;

  int num_blocks() const { return static_cast<int>(offsets.size()) - 1; }
  int size_of(int block) const { return offsets[block + 1] - offsets[block]; }

  bool Analyze(const SparseMatrix& matrix, std::string* error);
  // Numeric factorisation; false with the failing pivot's block in *failed_block.
  bool Factorize(const SparseMatrix& matrix, int* failed_block);
  void SolveWithFactor(const Vector& rhs, Vector* out);
};

namespace {

// The partition into blocks of at most 6 rows: the layout's blocks (each split into pieces of
// at most 6 rows) when the operator has a valid layout, else uniform blocks of block_size rows.
bool MakePartition(int n, const UnknownLayout* layout, int block_size,
                          std::vector<int>* offsets, std::vector<int>* layout_block,
                          std::string* error) {
  offsets->assign(1, 0);
  layout_block->clear();
  if (layout != nullptr) {
    // Only the offsets matter here (the keys are the warm starts' business): ascending from 0
    // to n, one more than the blocks.
    const std::vector<int>& layout_offsets = layout->block_offsets;
    bool valid = layout_offsets.size() == static_cast<std::size_t>(layout->num_blocks()) + 1 &&
                 layout_offsets.front() == 0 && layout_offsets.back() == n;
    for (std::size_t b = 0; valid && b + 1 < layout_offsets.size(); ++b) {
      valid = layout_offsets[b] < layout_offsets[b + 1];
    }
    if (!valid) {
      *error = "the operator's layout does not partition its " + std::to_string(n) +
               " rows into blocks (block_offsets must rise from 0 to " + std::to_string(n) +
               ", one more than block_keys)";
      return false;
    }
    for (int b = 0; b < layout->num_blocks(); ++b) {
      for (int row = layout->block_offsets[b]; row < layout->block_offsets[b + 1]; row += kBlock) {
        offsets->push_back(std::min(row + kBlock, layout->block_offsets[b + 1]));
        layout_block->push_back(b);
      }
    }
    return true;
  }
  for (int row = 0; row < n; row += block_size) {
    offsets->push_back(std::min(row + block_size, n));
    layout_block->push_back(-1);
  }
  return true;
}

// Merges runs of consecutive blocks of the partition (`offsets`, `layout_block`) into blocks of
// at most 6 rows where each block of the run is coupled to the one before it and, apart from
// the run itself, to exactly the same blocks (merge_alike_blocks in the header). The blocks'
// coupling sets come from the upper triangle of `matrix`, read both ways.
void MergeAlikeBlocks(const SparseMatrix& matrix, std::vector<int>* offsets,
                      std::vector<int>* layout_block, std::vector<int>* layout_block_last) {
  const int n = static_cast<int>(matrix.rows());
  const int nb = static_cast<int>(offsets->size()) - 1;
  *layout_block_last = *layout_block;
  std::vector<int> block_of_row(n);
  for (int b = 0; b < nb; ++b) {
    std::fill(block_of_row.begin() + (*offsets)[b], block_of_row.begin() + (*offsets)[b + 1], b);
  }
  // Each block's coupled blocks (itself excluded), sorted and unique.
  std::vector<std::vector<int>> coupled(nb);
  const int* outer = matrix.outerIndexPtr();
  const int* inner = matrix.innerIndexPtr();
  for (int row = 0; row < n; ++row) {
    const int b = block_of_row[row];
    for (int e = outer[row]; e < outer[row + 1]; ++e) {
      if (inner[e] < row) continue;
      const int k = block_of_row[inner[e]];
      if (k == b) continue;
      coupled[b].push_back(k);
      coupled[k].push_back(b);
    }
  }
  for (std::vector<int>& blocks : coupled) {
    std::sort(blocks.begin(), blocks.end());
    blocks.erase(std::unique(blocks.begin(), blocks.end()), blocks.end());
  }
  // The coupling set of `b` without the blocks first..last (the run and its candidate).
  const auto outside = [&](int b, int first, int last) {
    std::vector<int> kept;
    for (int k : coupled[b]) {
      if (k < first || k > last) kept.push_back(k);
    }
    return kept;
  };
  std::vector<int> merged_offsets(1, 0), merged_first, merged_last;
  for (int start = 0; start < nb;) {
    int end = start;  // the run is start..end
    while (end + 1 < nb &&
           (*offsets)[end + 2] - (*offsets)[start] <= kBlock &&
           std::binary_search(coupled[end + 1].begin(), coupled[end + 1].end(), end) &&
           outside(start, start, end + 1) == outside(end + 1, start, end + 1)) {
      ++end;
    }
    merged_offsets.push_back((*offsets)[end + 1]);
    merged_first.push_back((*layout_block)[start]);
    merged_last.push_back((*layout_block)[end]);
    start = end + 1;
  }
  offsets->swap(merged_offsets);
  layout_block->swap(merged_first);
  layout_block_last->swap(merged_last);
}

// True if MakePartition would give `offsets` (from the layout when `from_layout`), without
// building it: the check every solve makes before reusing the analysis, so it allocates nothing.
bool PartitionMatches(int n, const UnknownLayout* layout, int block_size,
                      const std::vector<int>& offsets, bool from_layout) {
  if (offsets.empty() || (layout != nullptr) != from_layout) return false;
  std::size_t next_offset = 1;
  auto matches = [&](int end) {
    return next_offset < offsets.size() && offsets[next_offset++] == end;
  };
  if (layout != nullptr) {
    if (layout->block_offsets.empty() || layout->size() != n ||
        layout->block_offsets.size() != static_cast<std::size_t>(layout->num_blocks()) + 1) {
      return false;
    }
    for (int b = 0; b < layout->num_blocks(); ++b) {
      for (int row = layout->block_offsets[b]; row < layout->block_offsets[b + 1]; row += kBlock) {
        if (!matches(std::min(row + kBlock, layout->block_offsets[b + 1]))) return false;
      }
    }
  } else {
    for (int row = 0; row < n; row += block_size) {
      if (!matches(std::min(row + block_size, n))) return false;
    }
  }
  return next_offset == offsets.size();
}

}  // namespace

bool BlockCholeskySolver::Impl::Analyze(const SparseMatrix& matrix, std::string* error) {
  analysed = false;
  factor_valid = false;
  factored_values.clear();
  const int n = static_cast<int>(matrix.rows());
  const int nb = num_blocks();
  std::vector<int> block_of_row(n);
  for (int b = 0; b < nb; ++b) {
    std::fill(block_of_row.begin() + offsets[b], block_of_row.begin() + offsets[b + 1], b);
  }
  const int* outer = matrix.outerIndexPtr();
  const int* inner = matrix.innerIndexPtr();

  // The block pattern's lower triangle by columns (column b: blocks k >= b coupled to b through
  // an upper-triangle entry of b's rows), the diagonal always present.
  std::vector<int> pattern_first(nb + 1, 0), pattern_rows;
  std::vector<int> marker(nb, -1);
  for (int b = 0; b < nb; ++b) {
    const std::size_t begin = pattern_rows.size();
    marker[b] = b;
    pattern_rows.push_back(b);
    for (int row = offsets[b]; row < offsets[b + 1]; ++row) {
      for (int e = outer[row]; e < outer[row + 1]; ++e) {
        if (inner[e] < row) continue;
        const int k = block_of_row[inner[e]];
        if (marker[k] != b) {
          marker[k] = b;
          pattern_rows.push_back(k);
        }
      }
    }
    std::sort(pattern_rows.begin() + static_cast<std::ptrdiff_t>(begin), pattern_rows.end());
    pattern_first[b + 1] = static_cast<int>(pattern_rows.size());
  }

  // AMD on the block graph, followed by CHOLMOD's postorder of the elimination tree (which keeps
  // a subtree's columns together in memory).
  {
    cholmod_common common;
    cholmod_start(&common);
    common.print = 0;
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_AMD;
    common.supernodal = CHOLMOD_SIMPLICIAL;
    common.postorder = 1;
    cholmod_sparse view{};
    view.nrow = view.ncol = static_cast<std::size_t>(nb);
    view.nzmax = pattern_rows.size();
    view.p = pattern_first.data();
    view.i = pattern_rows.data();
    view.stype = -1;
    view.itype = CHOLMOD_INT;
    view.xtype = CHOLMOD_PATTERN;
    view.dtype = CHOLMOD_DOUBLE;
    view.sorted = 1;
    view.packed = 1;
    cholmod_factor* symbolic = cholmod_analyze(&view, &common);
    if (symbolic == nullptr) {
      *error = "cholmod_analyze of the block pattern failed with status " +
               std::to_string(common.status);
      cholmod_finish(&common);
      return false;
    }
    const int* perm = static_cast<const int*>(symbolic->Perm);
    permutation.assign(perm, perm + nb);
    cholmod_free_factor(&symbolic, &common);
    cholmod_finish(&common);
  }
  position.assign(nb, 0);
  position_size.assign(nb, 0);
  for (int p = 0; p < nb; ++p) {
    position[permutation[p]] = p;
    position_size[p] = size_of(permutation[p]);
  }

  // A's lower block pattern in elimination order, by columns.
  std::vector<int> a_first(nb + 1, 0), a_rows(pattern_rows.size());
  for (int b = 0; b < nb; ++b) {
    for (int q = pattern_first[b]; q < pattern_first[b + 1]; ++q) {
      ++a_first[std::min(position[b], position[pattern_rows[q]]) + 1];
    }
  }
  for (int p = 0; p < nb; ++p) a_first[p + 1] += a_first[p];
  {
    std::vector<int> fill(a_first.begin(), a_first.end() - 1);
    for (int b = 0; b < nb; ++b) {
      for (int q = pattern_first[b]; q < pattern_first[b + 1]; ++q) {
        const int pb = position[b], pk = position[pattern_rows[q]];
        a_rows[fill[std::min(pb, pk)]++] = std::max(pb, pk);
      }
    }
  }

  // The block structure of L: column j's rows are A's rows of column j and the rows below j of
  // its elimination-tree children (column j is a child of its first off-diagonal row).
  first.assign(nb + 1, 0);
  row_index.clear();
  std::vector<int> child_head(nb, -1), sibling(nb, -1);
  std::fill(marker.begin(), marker.end(), -1);
  for (int j = 0; j < nb; ++j) {
    const std::size_t begin = row_index.size();
    marker[j] = j;
    row_index.push_back(j);
    for (int q = a_first[j]; q < a_first[j + 1]; ++q) {
      if (marker[a_rows[q]] != j) {
        marker[a_rows[q]] = j;
        row_index.push_back(a_rows[q]);
      }
    }
    for (int c = child_head[j]; c != -1; c = sibling[c]) {
      for (int q = first[c] + 1; q < first[c + 1]; ++q) {
        const int row = row_index[q];
        if (marker[row] != j) {
          marker[row] = j;
          row_index.push_back(row);
        }
      }
    }
    std::sort(row_index.begin() + static_cast<std::ptrdiff_t>(begin) + 1, row_index.end());
    first[j + 1] = static_cast<int>(row_index.size());
    if (first[j + 1] - first[j] > 1) {
      const int parent = row_index[first[j] + 1];
      sibling[j] = child_head[parent];
      child_head[parent] = j;
    }
  }

  // Where each upper-triangle CSR entry goes: the block (max, min) of its two blocks' positions,
  // transposed when its row's block comes later, grouped by column (a counting sort).
  std::vector<int> entry_column, entry_target, entry_source;
  for (int row = 0; row < n; ++row) {
    const int b = block_of_row[row];
    const int pb = position[b];
    for (int e = outer[row]; e < outer[row + 1]; ++e) {
      const int col = inner[e];
      if (col < row) continue;
      const int k = block_of_row[col];
      const int pk = position[k];
      int target_row_block, column, local_row, local_col;
      const int row_in_b = row - offsets[b], col_in_k = col - offsets[k];
      if (pb > pk) {
        target_row_block = pb, column = pk, local_row = row_in_b, local_col = col_in_k;
      } else if (pb < pk) {
        target_row_block = pk, column = pb, local_row = col_in_k, local_col = row_in_b;
      } else {
        target_row_block = column = pb;
        local_row = std::max(row_in_b, col_in_k);
        local_col = std::min(row_in_b, col_in_k);
      }
      const auto found = std::lower_bound(row_index.begin() + first[column],
                                          row_index.begin() + first[column + 1], target_row_block);
      const int slot_in_column = static_cast<int>(found - (row_index.begin() + first[column]));
      entry_column.push_back(column);
      entry_target.push_back(slot_in_column * kBlockEntries + local_row + kBlock * local_col);
      entry_source.push_back(e);
    }
  }
  gather_first.assign(nb + 1, 0);
  for (int column : entry_column) ++gather_first[column + 1];
  for (int p = 0; p < nb; ++p) gather_first[p + 1] += gather_first[p];
  gather_source.resize(entry_column.size());
  gather_target.resize(entry_column.size());
  {
    std::vector<int> fill(gather_first.begin(), gather_first.end() - 1);
    for (std::size_t e = 0; e < entry_column.size(); ++e) {
      const int at = fill[entry_column[e]]++;
      gather_source[at] = entry_source[e];
      gather_target[at] = entry_target[e];
    }
  }

  values.resize(row_index.size());
  slot.assign(nb, 0);
  head.assign(nb, -1);
  link.assign(nb, -1);
  next.assign(nb, 0);
  padded.resize(static_cast<Eigen::Index>(kBlock) * nb);
  double nonzeros = 0;
  for (int j = 0; j < nb; ++j) {
    const double column_size = size_of(permutation[j]);
    nonzeros += column_size * (column_size + 1) / 2;
    for (int q = first[j] + 1; q < first[j + 1]; ++q) {
      nonzeros += column_size * size_of(permutation[row_index[q]]);
    }
  }
  statistics.factor_nonzeros = nonzeros;
  factor_blocks = static_cast<double>(row_index.size());
  analysed = true;
  return true;
}

bool BlockCholeskySolver::Impl::Factorize(const SparseMatrix& matrix, int* failed_block) {
  factor_valid = false;
  factored_values.clear();
  const int nb = num_blocks();
  const double* source = matrix.valuePtr();
  std::fill(head.begin(), head.end(), -1);
  for (int j = 0; j < nb; ++j) {
    const int begin = first[j], end = first[j + 1];
    // Gather column j of A (the pivot padded with a unit diagonal).
    for (int q = begin; q < end; ++q) {
      slot[row_index[q]] = q;
      values[q].setZero();
    }
    for (int t = size_of(permutation[j]); t < kBlock; ++t) values[begin](t, t) = 1.0;
    double* column = values[begin].data();
    for (int g = gather_first[j]; g < gather_first[j + 1]; ++g) {
      column[gather_target[g]] = source[gather_source[g]];
    }
    // Subtract L_ik L_jk^T of every earlier column k with a block in row j.
    int k = head[j];
    head[j] = -1;
    while (k != -1) {
      const int following = link[k];
      const int p = next[k];  // row_index[p] == j
      const int size_k = position_size[k], size_j = position_size[j];
      if (size_k == kBlock && size_j == kBlock) {
        const Matrix6 coupling_transposed = values[p].transpose();
        for (int q = p; q < first[k + 1]; ++q) {
          const int size_i = position_size[row_index[q]];
          if (size_i == kBlock) {
            values[slot[row_index[q]]].noalias() -= values[q] * coupling_transposed;
          } else {
            SubtractProduct(values[q], values[p], size_i, size_j, size_k,
                            &values[slot[row_index[q]]]);
          }
        }
      } else {
        for (int q = p; q < first[k + 1]; ++q) {
          SubtractProduct(values[q], values[p], position_size[row_index[q]], size_j, size_k,
                          &values[slot[row_index[q]]]);
        }
      }
      next[k] = p + 1;
      if (p + 1 < first[k + 1]) {
        const int row = row_index[p + 1];
        link[k] = head[row];
        head[row] = k;
      }
      k = following;
    }
    if (!FactorPivotInPlace(&values[begin])) {
      *failed_block = permutation[j];
      return false;
    }
    const auto pivot_transposed = values[begin].transpose().triangularView<Eigen::Upper>();
    for (int q = begin + 1; q < end; ++q) {
      pivot_transposed.solveInPlace<Eigen::OnTheRight>(values[q]);
    }
    if (end - begin > 1) {
      next[j] = begin + 1;
      const int row = row_index[begin + 1];
      link[j] = head[row];
      head[row] = j;
    }
  }
  factor_valid = true;
  return true;
}

void BlockCholeskySolver::Impl::SolveWithFactor(const Vector& rhs, Vector* out) {
  const int nb = num_blocks();
  for (int p = 0; p < nb; ++p) {
    const int b = permutation[p];
    auto block = padded.segment<kBlock>(kBlock * p);
    block.setZero();
    block.head(size_of(b)) = rhs.segment(offsets[b], size_of(b));
  }
  // L y = b, then L^T x = y, block by block.
  for (int j = 0; j < nb; ++j) {
    auto y = padded.segment<kBlock>(kBlock * j);
    values[first[j]].triangularView<Eigen::Lower>().solveInPlace(y);
    for (int q = first[j] + 1; q < first[j + 1]; ++q) {
      padded.segment<kBlock>(kBlock * row_index[q]).noalias() -= values[q] * y;
    }
  }
  for (int j = nb - 1; j >= 0; --j) {
    Vector6 y = padded.segment<kBlock>(kBlock * j);
    for (int q = first[j] + 1; q < first[j + 1]; ++q) {
      y.noalias() -= values[q].transpose() * padded.segment<kBlock>(kBlock * row_index[q]);
    }
    values[first[j]].transpose().triangularView<Eigen::Upper>().solveInPlace(y);
    padded.segment<kBlock>(kBlock * j) = y;
  }
  out->resize(rhs.size());
  for (int p = 0; p < nb; ++p) {
    const int b = permutation[p];
    out->segment(offsets[b], size_of(b)) = padded.segment(kBlock * p, size_of(b));
  }
}

BlockCholeskySolver::BlockCholeskySolver(const BlockCholeskyOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {}

BlockCholeskySolver::~BlockCholeskySolver() = default;

SolverRequirements BlockCholeskySolver::requirements() const {
  SolverRequirements requirements;
  requirements.needs_matrix_entries = true;
  requirements.uses_initial_guess = false;
  return requirements;
}

const FactorizationStatistics* BlockCholeskySolver::factorization() const {
  return &impl_->statistics;
}
double BlockCholeskySolver::factor_blocks() const { return impl_->factor_blocks; }
int BlockCholeskySolver::partition_blocks() const {
  return impl_->analysed ? impl_->num_blocks() : -1;
}

std::size_t BlockCholeskySolver::FactorizationBytes() const {
  const Impl& impl = *impl_;
  if (!impl.analysed) return 0;
  const std::size_t ints =
      impl.offsets.size() + impl.layout_block.size() + impl.layout_block_last.size() +
      impl.piece_offsets.size() + impl.permutation.size() +
      impl.position.size() + impl.position_size.size() + impl.first.size() + impl.row_index.size() +
      impl.gather_first.size() + impl.gather_source.size() + impl.gather_target.size() +
      impl.slot.size() + impl.head.size() + impl.link.size() + impl.next.size();
  return sizeof(Matrix6) * impl.values.size() + sizeof(int) * ints +
         sizeof(double) * static_cast<std::size_t>(impl.padded.size());
}

void BlockCholeskySolver::DoSolve(const LinearOperator& op, const Vector& rhs,
                                  const StoppingCriteria&, const Bounds*, Vector* x,
                                  SolveSummary* summary_out) {
  SolveSummary& summary = *summary_out;
  auto finish = [&](TerminationType type, std::string message, int iterations) {
    summary.SetTermination(type, std::move(message), iterations);
  };
  std::string error;
  if (!options_.IsValid(&error)) {
    return finish(TerminationType::kInvalidInput, "invalid options: " + error, -1);
  }
  const SparseMatrix* matrix = op.sparse_matrix();  // present and compressed: checked by Solve
  const int n = static_cast<int>(matrix->rows());
  Impl& impl = *impl_;

  const UnknownLayout* layout = op.layout();
  if (!options_.reuse_symbolic_analysis || !impl.analysed ||
      !PartitionMatches(n, layout, options_.block_size, impl.piece_offsets, impl.from_layout) ||
      !impl.pattern.Matches(*matrix)) {
    std::vector<int> offsets, layout_block, layout_block_last;
    if (!MakePartition(n, layout, options_.block_size, &offsets, &layout_block, &error)) {
      return finish(TerminationType::kInvalidInput, error, -1);
    }
    impl.piece_offsets = offsets;
    if (options_.merge_alike_blocks) {
      MergeAlikeBlocks(*matrix, &offsets, &layout_block, &layout_block_last);
    } else {
      layout_block_last = layout_block;
    }
    impl.offsets = std::move(offsets);
    impl.layout_block = std::move(layout_block);
    impl.layout_block_last = std::move(layout_block_last);
    impl.from_layout = layout != nullptr;
    internal::Stopwatch analysis_clock;
    const bool analysed = impl.Analyze(*matrix, &error);
    impl.statistics.analysis_seconds += analysis_clock.ElapsedSeconds();
    if (!analysed) {
      impl.pattern.Clear();
      return finish(TerminationType::kNumericalFailure, error, 0);
    }
    impl.pattern.Store(*matrix);
    ++impl.statistics.num_symbolic_analyses;
  }

  const double* values = matrix->valuePtr();
  const auto num_values = static_cast<std::size_t>(matrix->nonZeros());
  if (options_.reuse_factorization && impl.factor_valid &&
      impl.factored_values.size() == num_values &&
      std::equal(values, values + num_values, impl.factored_values.begin())) {
    ++impl.statistics.num_reused_factorizations;
  } else {
    int failed_block = -1;
    internal::Stopwatch factorization_clock;
    const bool factorized = impl.Factorize(*matrix, &failed_block);
    impl.statistics.factorization_seconds += factorization_clock.ElapsedSeconds();
    ++impl.statistics.num_numeric_factorizations;
    if (!factorized) {
      std::ostringstream out;
      out << "matrix is not positive definite: the pivot of block " << failed_block << " (rows "
          << impl.offsets[failed_block] << ".." << impl.offsets[failed_block + 1] - 1 << " of "
          << n;
      if (impl.layout_block[failed_block] >= 0) {
        const int first = impl.layout_block[failed_block];
        const int last = impl.layout_block_last[failed_block];
        out << (first == last ? ", layout block " : ", layout blocks ") << first;
        if (last != first) out << ".." << last;
      }
      out << ") is not positive definite after the elimination of the blocks before it; x "
             "unchanged";
      return finish(TerminationType::kNumericalFailure, out.str(), 0);
    }
    if (options_.reuse_factorization) impl.factored_values.assign(values, values + num_values);
  }

  const auto solve = [&impl](const Vector& b, Vector* out) {
    impl.SolveWithFactor(b, out);
    return true;
  };
  internal::RefineAndFinish(op, rhs, options_.max_num_refinements, solve, "", &impl.solution,
                            &impl.residual, &impl.correction, x, &summary);
}

}  // namespace warmstart
