// Block LDL^T in tree order for loop-free rod assemblies (see the design note in the header).
#include "rod/tree_ldlt_solver.h"

#include <cmath>
#include <cstdint>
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
  return requirements;
}

bool TreeLdltSolver::IsLoopFree(const ProjectionSystem& system) {
  for (const ConstraintBlock& block : system.blocks()) {
    if (block.size != 6) return false;
  }
  return BipartiteGraphIsForest(system.num_blocks(), system.shared_segment_blocks());
}

bool TreeLdltSolver::Analyze(const ProjectionSystem& system) {
  analyzed_system_ = nullptr;
  ++num_symbolic_analyses_;
  if (!IsLoopFree(system)) return false;
  const int num_blocks = system.num_blocks();
  const std::vector<std::vector<int>>& groups = system.shared_segment_blocks();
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
  coupling_of.reserve(2 * system.num_couplings());
  for (int c = 0; c < system.num_couplings(); ++c) {
    coupling_of[PairKey(system.coupling_first(c), system.coupling_second(c))] = c;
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
        neighbours_.push_back({u, found->second, system.coupling_first(found->second) != e});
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
  work_.resize(system.num_couplings());
  diagonal_.resize(num_blocks);
  pivots_.resize(num_blocks);
  gains_.resize(neighbours_.size());
  analyzed_system_ = &system;
  analyzed_version_ = system.pattern_version();
  return true;
}

bool TreeLdltSolver::Factorize(const ProjectionSystem& system) {
  const int num_blocks = system.num_blocks();
  for (int b = 0; b < num_blocks; ++b) diagonal_[b] = system.diagonal_blocks()[b];
  // Working couplings oriented earlier -> later in the elimination order.
  for (int c = 0; c < system.num_couplings(); ++c) {
    const bool flip = position_[system.coupling_first(c)] > position_[system.coupling_second(c)];
    if (flip) {
      work_[c] = system.coupling_blocks()[c].transpose();
    } else {
      work_[c] = system.coupling_blocks()[c];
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

void TreeLdltSolver::DoSolve(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                             const warmstart::StoppingCriteria&, const warmstart::Bounds*,
                             warmstart::Vector* x, warmstart::SolveSummary* summary) {
  using warmstart::TerminationType;
  std::string error;
  if (!options_.IsValid(&error)) {
    return summary->SetTermination(TerminationType::kInvalidInput, "invalid options: " + error, -1);
  }
  const auto* system = dynamic_cast<const ProjectionSystem*>(&op);
  if (system == nullptr) {
    return summary->SetTermination(TerminationType::kInvalidInput,
                                   "needs a rod::ProjectionSystem (its blocks and couplings)", -1);
  }
  if (analyzed_system_ != system || analyzed_version_ != system->pattern_version() ||
      static_cast<int>(order_.size()) != system->num_blocks() ||
      static_cast<int>(work_.size()) != system->num_couplings()) {
    if (!Analyze(*system)) {
      return summary->SetTermination(
          TerminationType::kInvalidInput,
          "the system is not a loop-free structure of 6-row blocks (use CHOLMOD)", -1);
    }
  }
  if (!Factorize(*system)) {
    return summary->SetTermination(TerminationType::kNumericalFailure,
                                   "a pivot block is not positive definite", 0);
  }
  internal::SolveRefineAndReport(
      op, rhs, options_.max_num_refinements, "tree block LDL^T solve",
      [this](const warmstart::Vector& b, warmstart::Vector* solution) { SolveFactorized(b, solution); },
      x, &residual_, &correction_, summary);
}

}  // namespace rod
