// Sparse Cholesky of an SPD matrix made of small dense blocks (at most 6 x 6), with dense
// fixed-size 6x6 kernels: the exact solver for block-structured systems with loops, where the
// scalar simplicial factorisation spends its time on index work and the supernodal one on BLAS
// calls too small to pay.
//
// Design note. The unknowns are partitioned into blocks of 1 to 6 rows. The partition comes from
// the operator's UnknownLayout (LinearOperator::layout()) when it has one: that is the library's
// own, generic statement of how the unknowns group (a rod's joints are 6-row blocks, a contact a
// 1-row block), so this solver needs to know nothing of the physics behind it; a layout block of
// more than 6 rows is split into pieces of at most 6, and an operator without a layout is cut
// into uniform blocks of BlockCholeskyOptions::block_size rows. Every block is stored padded to
// 6x6, the padding rows and columns zero except a unit diagonal: the padded matrix is the
// original one plus decoupled identity rows, its factor the original factor plus identity. The
// updates between three 6-row blocks are fixed-size 6x6 products; an update that involves a
// smaller block runs over its true rows only (the padding is zero off the pivots), and pivots and
// triangular solves stay padded. So that small blocks do not each pay for a block, consecutive
// blocks of the partition that couple to each other and to the same other blocks (the normal
// and friction rows of one contact, the two ends of a segment on the ground: one row each in the
// layout, the same segments behind them) are merged into one block of up to 6 rows
// (merge_alike_blocks). Their rows have the same pattern, so the merge adds no fill to L; it
// only replaces several blocks by one.
//
// Symbolic analysis, once per pattern (the CSR pattern and the partition; kept while both
// repeat, as CholmodSolver does): the block graph is ordered by AMD through cholmod_analyze on
// the block pattern (with CHOLMOD's elimination-tree postorder), then the block structure of L
// is computed column by column (a column's rows are its own rows of A and those of its
// elimination-tree children), and a map from each upper-triangle CSR entry to its place in the
// block storage is laid out. Numeric factorisation: left-looking by block columns (for column j:
// gather A's blocks, subtract L_ik L_jk^T for every earlier column k with L_jk != 0, found
// through linked lists as in left-looking sparse Cholesky, then factor the pivot
// L_jj L_jj^T = D_j and form L_ij = A_ij L_jj^-T), with no allocation after the analysis. Only
// the upper triangle of the CSR matrix is read (as CholmodSolver reads it).
//
// Stopping rule and reporting as CholmodSolver: the guess is ignored, the residual is recomputed
// from the solution, up to max_num_refinements steps of iterative refinement are taken while
// ||b - A x|| > max(rtol ||b||, atol), and a residual still above it is kNumericalFailure
// (ill-conditioning), never kConverged. A pivot block that is not positive definite is a
// numerical failure whose message names the block (its rows and its layout block), x untouched.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "warmstart/linear_solver.h"

namespace warmstart {

struct BlockCholeskyOptions {
  /// Rows per block for an operator without a layout (the last block takes the rest), 1..6.
  int block_size = 6;
  /// Steps of iterative refinement when the first solve misses the residual test, 0..10.
  int max_num_refinements = 2;
  bool reuse_symbolic_analysis = true;  ///< Keep the analysis while the pattern is unchanged.
  /// Skip the numeric factorisation when the matrix is bitwise the last factorised one.
  bool reuse_factorization = true;
  /// Merge consecutive blocks of the partition that are coupled to each other and to the same
  /// other blocks, up to 6 rows (see the design note); false keeps the partition as it is.
  bool merge_alike_blocks = true;
  bool IsValid(std::string* error) const;
};

class BlockCholeskySolver final : public LinearSolver {
 public:
  explicit BlockCholeskySolver(const BlockCholeskyOptions& options = {});
  ~BlockCholeskySolver() override;
  BlockCholeskySolver(const BlockCholeskySolver&) = delete;
  BlockCholeskySolver& operator=(const BlockCholeskySolver&) = delete;

  std::string Name() const override { return "block_cholesky"; }
  /// Entries, SPD; ignores the guess; no bounds.
  SolverRequirements requirements() const override;

  /// Its counters; factor_nonzeros counts the scalar entries of L the stored blocks represent
  /// (lower triangle with the diagonal, padding excluded; comparable to CHOLMOD's).
  const FactorizationStatistics* factorization() const override;
  /// Off-diagonal plus diagonal blocks of L, -1 before the first analysis.
  double factor_blocks() const;
  /// Blocks of the partition the last analysis factorised (after merge_alike_blocks), -1 before
  /// the first.
  int partition_blocks() const;
  /// Bytes held between solves: the 6x6 blocks of L (288 bytes each), their row indices and
  /// column pointers, the permutation, the CSR-to-block map (two ints per upper entry), the
  /// factorisation's integer workspace and the solve's padded vector. 0 before the first solve.
  std::size_t FactorizationBytes() const;

 protected:
  void DoSolve(const LinearOperator& op, const Vector& rhs, const StoppingCriteria& criteria,
               const Bounds* bounds, Vector* x, SolveSummary* summary) override;

 private:
  struct Impl;
  BlockCholeskyOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace warmstart
