// The exact solver for loop-free rod assemblies (trees, forests): block LDL^T of the projection
// matrix in tree order, leaves to root, linear in the number of joints and without fill-in
// (Deul, Kugelstadt, Weiler, Bender 2018, "Direct Position-Based Solver for Stiff Rods"), as a
// warmstart::LinearSolver ("direct" picks it for assemblies without loops).
//
// Design note. The blocks of S are the joints; two blocks couple when they share a movable
// segment, so the blocks acting on one segment form a clique of the block graph. The structure is
// loop-free when the bipartite graph of blocks and shared segments is a forest. Rooting each tree
// at a block and eliminating blocks in post-order (children before parents), a block's later
// neighbours are the other members of its parent segment's clique that are still there: they are
// already coupled to each other, so the elimination creates no new block (no fill). For block e
// with pivot P_e and later neighbours u, v:  G_eu = P_e^-1 S_eu,  D_u -= S_eu^T G_eu,
// S_uv -= S_eu^T G_ev; the solve is z_u -= G_eu^T z_e forward and x_e = P_e^-1 z_e - sum G_eu x_u
// backward. A chain is the special case with one later neighbour per block (block Thomas), but
// the chain solver (block_tridiagonal_solver.h) stays its fast path: it needs no index lists. The
// symbolic phase (order, neighbour lists) runs once per structure (ProjectionSystem's
// pattern_version); the numeric phase per solve. The guess is ignored, 0 iterations are reported,
// and up to max_num_refinements steps of iterative refinement are taken as in the chain solver.
// Any other operator must expose a sparse matrix of 6x6 blocks whose block graph is a tree of
// cliques (the cliques are recovered from the pattern: the two ends of an edge and their common
// neighbours, which must be pairwise coupled and own no edge of another clique); its blocks are
// copied out and analysed at every solve. Other structures (a loop, blocks of other sizes) are
// rejected as invalid input with the reason, x untouched.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "rod/block_tridiagonal_solver.h"
#include "rod/rod_model.h"
#include "warmstart/linear_solver.h"

namespace rod {

class ProjectionSystem;

/// The chain solver's options (max_num_refinements).
using TreeLdltOptions = BlockTridiagonalOptions;

class TreeLdltSolver final : public warmstart::LinearSolver {
 public:
  explicit TreeLdltSolver(const TreeLdltOptions& options = {});

  std::string Name() const override { return "tree_ldlt"; }
  /// A rod::ProjectionSystem of 6-row blocks whose block structure is loop-free, or a sparse
  /// matrix of 6x6 blocks whose block graph is a tree of cliques; ignores the guess; no bounds.
  warmstart::SolverRequirements requirements() const override;

  /// True if the system's blocks all have 6 rows and its structure has no loop (IsLoopFree), so
  /// that this solver factorises it without fill.
  static bool IsLoopFree(const ProjectionSystem& system);

  /// How many symbolic analyses (orderings) were run.
  int num_symbolic_analyses() const { return num_symbolic_analyses_; }
  /// Bytes of the numeric factorisation held between solves: the pivots' 6x6 Cholesky factors,
  /// the gains G_eu and the working couplings (8 bytes per double), plus the int index lists of
  /// the ordering (order, positions, neighbour and pair lists). 0 before the first solve.
  size_t FactorizationBytes() const;

 protected:
  void DoSolve(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
               const warmstart::StoppingCriteria& criteria, const warmstart::Bounds* bounds,
               warmstart::Vector* x, warmstart::SolveSummary* summary) override;

 private:
  // The ordering and the neighbour lists of num_blocks blocks with the given cliques and
  // couplings (first < second); false if the structure has a loop.
  bool Analyze(int num_blocks, const std::vector<std::vector<int>>& groups,
               const std::vector<int>& coupling_first, const std::vector<int>& coupling_second);
  // Numeric factorisation of the analysed structure: per block D_b, per coupling S_{first,second}.
  bool Factorize(const std::vector<Matrix6>& diagonal, const std::vector<Matrix6>& couplings);
  // Copies the 6x6 blocks of `matrix` (its upper triangle) and recovers the cliques; false with
  // the reason if the rows are not 6x6 blocks or the block graph is not a tree of cliques.
  bool ExtractBlocks(const warmstart::SparseMatrix& matrix, std::string* reason);
  void SolveFactorized(const warmstart::Vector& rhs, warmstart::Vector* x) const;

  TreeLdltOptions options_;
  const ProjectionSystem* analyzed_system_ = nullptr;
  int analyzed_version_ = -1;
  int num_symbolic_analyses_ = 0;
  std::vector<int> order_;  // blocks in elimination order
  // Per elimination step p: its later neighbours neighbours_[first_[p] .. first_[p + 1]) as
  // (block, coupling, transposed: the system stores S_ue rather than S_eu).
  std::vector<int> first_;
  struct Neighbour {
    int block = 0;
    int coupling = 0;
    bool transposed = false;
  };
  std::vector<Neighbour> neighbours_;
  // Per step, the updates S_uv -= S_eu^T G_ev between its later neighbours: pairs of indices
  // into neighbours_ (u, v) and the coupling of (u, v), oriented u before v in the order.
  struct PairUpdate {
    int u = 0, v = 0;  // indices into neighbours_
    int coupling = 0;
  };
  std::vector<int> first_pair_;
  std::vector<PairUpdate> pairs_;
  std::vector<int> position_;  // block -> elimination step
  std::vector<char> flipped_;  // per coupling: its second block comes first in the order
  // Numeric: per coupling the working block A_c = S_{earlier, later}; per block the pivot; per
  // neighbour entry G_eu.
  std::vector<Matrix6, Eigen::aligned_allocator<Matrix6>> work_;
  std::vector<Matrix6, Eigen::aligned_allocator<Matrix6>> diagonal_;
  std::vector<Eigen::LLT<Matrix6>, Eigen::aligned_allocator<Eigen::LLT<Matrix6>>> pivots_;
  std::vector<Matrix6, Eigen::aligned_allocator<Matrix6>> gains_;
  warmstart::Vector residual_, correction_;
  // Blocks copied from a sparse matrix (the operators that are not a ProjectionSystem).
  std::vector<Matrix6> extracted_diagonal_, extracted_couplings_;
  std::vector<int> extracted_first_, extracted_second_;
  std::vector<std::vector<int>> extracted_groups_;
};

}  // namespace rod
