// Block LDL^T in tree order for loop-free rod assemblies (see the design note in the header).
#include "rod/tree_ldlt_solver.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <numeric>
#include <unordered_map>

#include "rod/projection_system.h"
#include "refined_direct_solve.h"

namespace rod {
namespace {

std::uint64_t PairKey(int i, int k) {
  if (i > k) std::swap(i, k);
  return (static_cast<std::uint64_t>(i) << 32) | static_cast<std::uint32_t>(k);
}

// Union-find over the bipartite graph of blocks and shared segments: true if it is a forest.
bool BipartiteGraphIsForest(int num_blocks, const std::vector<std::vector<int>>& groups) {
  std::vector<int> parent(num_blocks + groups.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int node) {
    while (parent[node] != node) node = parent[node] = parent[parent[node]];
    return node;
  };
  for (size_t g = 0; g < groups.size(); ++g) {
    const int group_node = num_blocks + static_cast<int>(g);
    for (int block : groups[g]) {
      const int a = find(block), b = find(group_node);
      if (a == b) return false;  // this edge closes a loop
      parent[a] = b;
    }
  }
  return true;
}

}  // namespace

TreeLdltSolver::TreeLdltSolver(const TreeLdltOptions& options) : options_(options) {}

warmstart::SolverRequirements TreeLdltSolver::requirements() const {
  warmstart::SolverRequirements requirements;
  requirements.uses_initial_guess = false;
  requirements.needs_loop_free_blocks = true;
  return requirements;
}

bool TreeLdltSolver::IsLoopFree(const ProjectionSystem& system) {
  for (const ConstraintBlock& block : system.blocks()) {
    if (block.size != 6) return false;
  }
  return BipartiteGraphIsForest(system.num_blocks(), system.shared_segment_blocks());
}

bool TreeLdltSolver::Analyze(int num_blocks, const std::vector<std::vector<int>>& groups,
                             const std::vector<int>& coupling_first,
                             const std::vector<int>& coupling_second) {
  analyzed_system_ = nullptr;
  analyzed_version_ = -1;
  ++num_symbolic_analyses_;
  if (!BipartiteGraphIsForest(num_blocks, groups)) return false;
  const int num_couplings = static_cast<int>(coupling_first.size());
  std::vector<std::vector<int>> groups_of_block(num_blocks);
  for (size_t g = 0; g < groups.size(); ++g) {
    for (int block : groups[g]) groups_of_block[block].push_back(static_cast<int>(g));
  }
  // Breadth-first from each unvisited block; the reversed visit order puts every block after
  // all blocks below it (leaves first).
  std::vector<int> parent_group(num_blocks, -1);
  std::vector<char> visited_block(num_blocks, 0), visited_group(groups.size(), 0);
  std::vector<int> visit;
  visit.reserve(num_blocks);
  for (int root = 0; root < num_blocks; ++root) {
    if (visited_block[root]) continue;
    visited_block[root] = 1;
    size_t head = visit.size();
    visit.push_back(root);
    while (head < visit.size()) {
      const int block = visit[head++];
      for (int g : groups_of_block[block]) {
        if (visited_group[g]) continue;
        visited_group[g] = 1;
        for (int child : groups[g]) {
          if (visited_block[child]) continue;
          visited_block[child] = 1;
          parent_group[child] = g;
          visit.push_back(child);
        }
      }
    }
  }
  order_.assign(visit.rbegin(), visit.rend());
  position_.assign(num_blocks, 0);
  for (int p = 0; p < num_blocks; ++p) position_[order_[p]] = p;

  std::unordered_map<std::uint64_t, int> coupling_of;
  coupling_of.reserve(2 * num_couplings);
  flipped_.resize(num_couplings);
  for (int c = 0; c < num_couplings; ++c) {
    coupling_of[PairKey(coupling_first[c], coupling_second[c])] = c;
    flipped_[c] = position_[coupling_first[c]] > position_[coupling_second[c]];
  }
  first_.assign(num_blocks + 1, 0);
  first_pair_.assign(num_blocks + 1, 0);
  neighbours_.clear();
  pairs_.clear();
  for (int p = 0; p < num_blocks; ++p) {
    const int e = order_[p];
    const int begin = static_cast<int>(neighbours_.size());
    if (parent_group[e] >= 0) {
      for (int u : groups[parent_group[e]]) {
        if (position_[u] <= p) continue;
        const auto found = coupling_of.find(PairKey(e, u));
        if (found == coupling_of.end()) return false;  // a clique without its coupling: a bug
        neighbours_.push_back({u, found->second, coupling_first[found->second] != e});
      }
    }
    const int end = static_cast<int>(neighbours_.size());
    for (int m = begin; m < end; ++m) {
      for (int n = begin; n < end; ++n) {
        if (position_[neighbours_[m].block] >= position_[neighbours_[n].block]) continue;
        const auto found = coupling_of.find(PairKey(neighbours_[m].block, neighbours_[n].block));
        if (found == coupling_of.end()) return false;
        pairs_.push_back({m, n, found->second});
      }
    }
    first_[p + 1] = end;
    first_pair_[p + 1] = static_cast<int>(pairs_.size());
  }
  work_.resize(num_couplings);
  diagonal_.resize(num_blocks);
  pivots_.resize(num_blocks);
  gains_.resize(neighbours_.size());
  return true;
}

bool TreeLdltSolver::Factorize(const std::vector<Matrix6>& diagonal,
                               const std::vector<Matrix6>& couplings) {
  const int num_blocks = static_cast<int>(order_.size());
  for (int b = 0; b < num_blocks; ++b) diagonal_[b] = diagonal[b];
  // Working couplings oriented earlier -> later in the elimination order.
  for (size_t c = 0; c < couplings.size(); ++c) {
    if (flipped_[c]) {
      work_[c] = couplings[c].transpose();
    } else {
      work_[c] = couplings[c];
    }
  }
  for (int p = 0; p < num_blocks; ++p) {
    const int e = order_[p];
    if (!diagonal_[e].allFinite()) return false;
    pivots_[p].compute(diagonal_[e]);
    if (pivots_[p].info() != Eigen::Success) return false;
    for (int n = first_[p]; n < first_[p + 1]; ++n) {
      const Matrix6& coupling = work_[neighbours_[n].coupling];
      gains_[n] = pivots_[p].solve(coupling);
      diagonal_[neighbours_[n].block].noalias() -= coupling.transpose() * gains_[n];
    }
    for (int q = first_pair_[p]; q < first_pair_[p + 1]; ++q) {
      const PairUpdate& pair = pairs_[q];
      work_[pair.coupling].noalias() -=
          work_[neighbours_[pair.u].coupling].transpose() * gains_[pair.v];
    }
  }
  return true;
}

void TreeLdltSolver::SolveFactorized(const warmstart::Vector& rhs, warmstart::Vector* x) const {
  const int num_blocks = static_cast<int>(order_.size());
  if (x != &rhs) *x = rhs;
  warmstart::Vector& z = *x;
  for (int p = 0; p < num_blocks; ++p) {
    const int e = order_[p];
    for (int n = first_[p]; n < first_[p + 1]; ++n) {
      z.segment<6>(6 * neighbours_[n].block).noalias() -=
          gains_[n].transpose() * z.segment<6>(6 * e);
    }
  }
  for (int p = num_blocks - 1; p >= 0; --p) {
    const int e = order_[p];
    Vector6 value = pivots_[p].solve(Vector6(z.segment<6>(6 * e)));
    for (int n = first_[p]; n < first_[p + 1]; ++n) {
      value.noalias() -= gains_[n] * z.segment<6>(6 * neighbours_[n].block);
    }
    z.segment<6>(6 * e) = value;
  }
}

size_t TreeLdltSolver::FactorizationBytes() const {
  const size_t matrix6 = sizeof(double) * 36;
  const size_t doubles = matrix6 * (work_.size() + diagonal_.size() + pivots_.size() + gains_.size());
  const size_t indices =
      sizeof(int) * (order_.size() + position_.size() + first_.size() + first_pair_.size()) +
      sizeof(Neighbour) * neighbours_.size() + sizeof(PairUpdate) * pairs_.size() +
      flipped_.size();
  return doubles + indices;
}

bool TreeLdltSolver::ExtractBlocks(const warmstart::SparseMatrix& matrix, std::string* reason) {
  if (matrix.rows() % 6 != 0) {
    *reason = std::to_string(matrix.rows()) + " rows is not a multiple of 6";
    return false;
  }
  const int num_blocks = static_cast<int>(matrix.rows()) / 6;
  extracted_diagonal_.assign(num_blocks, Matrix6::Zero());
  extracted_couplings_.clear();
  extracted_first_.clear();
  extracted_second_.clear();
  std::unordered_map<std::uint64_t, int> coupling_of;
  std::vector<std::vector<int>> adjacent(num_blocks);
  for (int row = 0; row < matrix.outerSize(); ++row) {
    const int i = row / 6;
    for (warmstart::SparseMatrix::InnerIterator it(matrix, row); it; ++it) {
      const int k = static_cast<int>(it.col()) / 6;
      if (k == i) {
        extracted_diagonal_[i](row % 6, it.col() % 6) = it.value();
      } else if (k > i) {
        auto [found, inserted] =
            coupling_of.try_emplace(PairKey(i, k), static_cast<int>(extracted_first_.size()));
        if (inserted) {
          extracted_first_.push_back(i);
          extracted_second_.push_back(k);
          extracted_couplings_.push_back(Matrix6::Zero());
          adjacent[i].push_back(k);
          adjacent[k].push_back(i);
        }
        extracted_couplings_[found->second](row % 6, it.col() % 6) = it.value();
      }
    }
  }
  for (std::vector<int>& list : adjacent) std::sort(list.begin(), list.end());
  // In a tree of cliques an edge's clique is its two ends and their common neighbours; each
  // clique must be complete and own its edges alone, and the forest test in Analyze rejects
  // cliques joined in a cycle.
  extracted_groups_.clear();
  std::vector<char> assigned(extracted_first_.size(), 0);
  for (size_t c = 0; c < extracted_first_.size(); ++c) {
    if (assigned[c]) continue;
    const int u = extracted_first_[c], v = extracted_second_[c];
    std::vector<int> clique;
    std::set_intersection(adjacent[u].begin(), adjacent[u].end(), adjacent[v].begin(),
                          adjacent[v].end(), std::back_inserter(clique));
    clique.push_back(u);
    clique.push_back(v);
    std::sort(clique.begin(), clique.end());
    for (size_t m = 0; m < clique.size(); ++m) {
      for (size_t n = m + 1; n < clique.size(); ++n) {
        const auto found = coupling_of.find(PairKey(clique[m], clique[n]));
        if (found == coupling_of.end() || assigned[found->second]) {
          *reason = "the block graph is not a tree of cliques (blocks " + std::to_string(u) +
                    " and " + std::to_string(v) + " lie on a loop)";
          return false;
        }
        assigned[found->second] = 1;
      }
    }
    extracted_groups_.push_back(std::move(clique));
  }
  return true;
}

void TreeLdltSolver::DoSolve(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                             const warmstart::StoppingCriteria&, const warmstart::Bounds*,
                             warmstart::Vector* x, warmstart::SolveSummary* summary) {
  using warmstart::TerminationType;
  std::string error;
  if (!options_.IsValid(&error)) {
    return summary->SetTermination(TerminationType::kInvalidInput, "invalid options: " + error, -1);
  }
  const std::string refused = "the matrix is not a loop-free structure of 6x6 blocks";
  const auto* system = dynamic_cast<const ProjectionSystem*>(&op);
  const std::vector<Matrix6>* diagonal = nullptr;
  const std::vector<Matrix6>* couplings = nullptr;
  if (system != nullptr) {
    if (analyzed_system_ != system || analyzed_version_ != system->pattern_version() ||
        static_cast<int>(order_.size()) != system->num_blocks() ||
        static_cast<int>(work_.size()) != system->num_couplings()) {
      for (int b = 0; b < system->num_blocks(); ++b) {
        if (system->blocks()[b].size != 6) {
          return summary->SetTermination(
              TerminationType::kInvalidInput,
              refused + ": block " + std::to_string(b) + " has " +
                  std::to_string(system->blocks()[b].size) + " rows (use CHOLMOD)",
              -1);
        }
      }
      std::vector<int> first(system->num_couplings()), second(system->num_couplings());
      for (int c = 0; c < system->num_couplings(); ++c) {
        first[c] = system->coupling_first(c);
        second[c] = system->coupling_second(c);
      }
      if (!Analyze(system->num_blocks(), system->shared_segment_blocks(), first, second)) {
        return summary->SetTermination(
            TerminationType::kInvalidInput,
            refused + ": its blocks and shared segments form a loop (use CHOLMOD)", -1);
      }
      analyzed_system_ = system;
      analyzed_version_ = system->pattern_version();
    }
    diagonal = &system->diagonal_blocks();
    couplings = &system->coupling_blocks();
  } else if (op.sparse_matrix() != nullptr) {
    std::string reason;
    if (!ExtractBlocks(*op.sparse_matrix(), &reason)) {
      return summary->SetTermination(TerminationType::kInvalidInput,
                                     refused + ": " + reason + " (use CHOLMOD)", -1);
    }
    if (!Analyze(static_cast<int>(extracted_diagonal_.size()), extracted_groups_, extracted_first_,
                 extracted_second_)) {
      return summary->SetTermination(
          TerminationType::kInvalidInput,
          refused + ": the block graph's cliques form a loop (use CHOLMOD)", -1);
    }
    diagonal = &extracted_diagonal_;
    couplings = &extracted_couplings_;
  } else {
    return summary->SetTermination(
        TerminationType::kInvalidInput,
        "needs a rod::ProjectionSystem or an operator with a sparse matrix of 6x6 blocks "
        "(matrix-free operators have neither)",
        -1);
  }
  if (!Factorize(*diagonal, *couplings)) {
    return summary->SetTermination(TerminationType::kNumericalFailure,
                                   "a pivot block is not positive definite", 0);
  }
  internal::SolveRefineAndReport(
      op, rhs, options_.max_num_refinements, "tree block LDL^T solve",
      [this](const warmstart::Vector& b, warmstart::Vector* solution) { SolveFactorized(b, solution); },
      x, &residual_, &correction_, summary);
}

}  // namespace rod
