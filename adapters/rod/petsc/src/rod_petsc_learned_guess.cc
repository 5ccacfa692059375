// The rod network per rank on its joints and their halo (see the header's design note).
#include "rod/rod_petsc_learned_guess.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "rod/rod_graph.h"
#include "warmstart_petsc/galerkin_projection.h"

namespace rod {
namespace {

constexpr int kStateSize = 7;   // x, y, z, w, qx, qy, qz per segment
constexpr int kJointRows = 6;
// Solutions the projection base keeps: RodBaseGuess's projection(4), the serial base.
constexpr int kProjectionHistory = 4;

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Adds to `nodes` (sorted, unique) every segment within `depth` hops of them over the joints.
std::vector<int> GrowByHops(const std::vector<std::vector<int>>& neighbours, std::vector<int> nodes,
                            int depth) {
  std::vector<char> seen(neighbours.size(), 0);
  for (int s : nodes) seen[s] = 1;
  std::vector<int> frontier = nodes;
  for (int hop = 0; hop < depth && !frontier.empty(); ++hop) {
    std::vector<int> next;
    for (int s : frontier) {
      for (int t : neighbours[s]) {
        if (!seen[t]) {
          seen[t] = 1;
          next.push_back(t);
          nodes.push_back(t);
        }
      }
    }
    frontier = std::move(next);
  }
  std::sort(nodes.begin(), nodes.end());
  return nodes;
}

}  // namespace

bool RodPetscGuessOptions::IsValid(std::string* error) const {
  if (halo_depth < -1) {
    if (error != nullptr) {
      *error = "halo_depth: value " + std::to_string(halo_depth) +
               " is out of range (-1 for the network's receptive field, or a depth >= 0)";
    }
    return false;
  }
  return true;
}

std::unique_ptr<RodPetscLearnedGuess> RodPetscLearnedGuess::Create(
    MPI_Comm comm, const RodNetwork& network, const RodModel& model,
    const RodPetscGuessOptions& options, std::string* error) {
  if (!options.IsValid(error)) return nullptr;
  if (network.network == nullptr) {
    *error = "no network (load one with rod::LoadRodNetwork)";
    return nullptr;
  }
  const gnn::GraphNetworkConfig& config = network.network->config();
  if (config.is_multilevel()) {
    *error = "the network is multilevel (max_num_levels " + std::to_string(config.max_num_levels) +
             "): its coarse levels pool over the whole graph, so no halo reproduces it; the "
             "distributed guess needs a single-level network";
    return nullptr;
  }
  if (!CheckNetworkRole(network.encoding, /*step_start=*/false, error)) return nullptr;
  if (network.encoding.residual_input) {
    // Its features need S x_base and the joints' diagonal blocks of the distributed operator,
    // which this guess does not form: refused rather than run with zero features.
    *error = "rod encoding " + network.encoding.ToJson().dump() +
             ": residual_input is not supported by the distributed guess";
    return nullptr;
  }
  std::string shape_error;
  if (!bridge::NetworkFitsShape(*network.network, RodEncodingShape(network.encoding),
                                &shape_error)) {
    *error = shape_error + " (rod encoding " + network.encoding.ToJson().dump() + ")";
    return nullptr;
  }
  std::unique_ptr<RodPetscLearnedGuess> guess(new RodPetscLearnedGuess(comm, network, model));
  guess->halo_depth_ =
      options.halo_depth >= 0 ? options.halo_depth : std::max(0, config.num_blocks - 1);
  // PETSc's default split of the segments (PetscSplitOwnership), its first one by a prefix sum.
  PetscInt local = PETSC_DECIDE, global = model.num_segments();
  int first = 0;
  if (PetscSplitOwnership(comm, &local, &global) != 0) {
    *error = "PetscSplitOwnership failed for " + std::to_string(model.num_segments()) + " segments";
    return nullptr;
  }
  int count = static_cast<int>(local);
  MPI_Exscan(&count, &first, 1, MPI_INT, MPI_SUM, comm);
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  guess->first_segment_ = rank == 0 ? 0 : first;
  guess->num_owned_segments_ = count;
  return guess;
}

RodPetscLearnedGuess::RodPetscLearnedGuess(MPI_Comm comm, const RodNetwork& network,
                                           const RodModel& model)
    : comm_(comm), network_(network), model_(&model) {
  segment_rod_.assign(model.num_segments(), 0);
  for (int rod = 0; rod < model.num_rods(); ++rod) {
    const RodRange& range = model.rods()[rod];
    for (int i = 0; i < range.num_segments; ++i) segment_rod_[range.first_segment + i] = rod;
  }
}

RodPetscLearnedGuess::~RodPetscLearnedGuess() {
  Reset();
  DestroyPlan();
}

PetscErrorCode RodPetscLearnedGuess::DestroyPlan() {
  PetscFunctionBeginUser;
  PetscCall(VecScatterDestroy(&state_scatter_));
  PetscCall(VecScatterDestroy(&rows_scatter_));
  PetscCall(VecDestroy(&state_global_));
  PetscCall(VecDestroy(&state_seen_));
  PetscCall(VecDestroy(&rows_global_));
  PetscCall(VecDestroy(&rows_seen_));
  PetscCall(VecDestroy(&base_));
  plan_first_row_ = plan_num_rows_ = plan_global_size_ = -1;
  PetscFunctionReturn(0);
}

void RodPetscLearnedGuess::Reset() {
  for (Vec& v : history_) VecDestroy(&v);
  history_.clear();
}

bool RodPetscLearnedGuess::SetOwnedState(const std::vector<Vector3>& positions,
                                         const std::vector<Quaternion>& orientations,
                                         std::string* error) {
  if (static_cast<int>(positions.size()) != num_owned_segments_ ||
      static_cast<int>(orientations.size()) != num_owned_segments_) {
    *error = "SetOwnedState: " + std::to_string(positions.size()) + " positions and " +
             std::to_string(orientations.size()) + " orientations given, this rank owns " +
             std::to_string(num_owned_segments_) + " segments (" + std::to_string(first_segment_) +
             " to " + std::to_string(first_segment_ + num_owned_segments_ - 1) + ")";
    return false;
  }
  owned_state_.resize(static_cast<size_t>(kStateSize) * num_owned_segments_);
  for (int i = 0; i < num_owned_segments_; ++i) {
    PetscScalar* out = owned_state_.data() + kStateSize * i;
    const Quaternion& q = orientations[i];
    out[0] = positions[i].x(), out[1] = positions[i].y(), out[2] = positions[i].z();
    out[3] = q.w(), out[4] = q.x(), out[5] = q.y(), out[6] = q.z();
  }
  has_state_ = true;
  return true;
}

bool RodPetscLearnedGuess::SetOwnedStateFrom(const RodState& state, std::string* error) {
  if (static_cast<int>(state.positions.size()) != model_->num_segments() ||
      static_cast<int>(state.orientations.size()) != model_->num_segments()) {
    *error = "SetOwnedStateFrom: the state has " + std::to_string(state.positions.size()) +
             " segments, the model " + std::to_string(model_->num_segments());
    return false;
  }
  const auto begin = static_cast<std::ptrdiff_t>(first_segment_);
  const auto end = begin + num_owned_segments_;
  return SetOwnedState({state.positions.begin() + begin, state.positions.begin() + end},
                       {state.orientations.begin() + begin, state.orientations.begin() + end},
                       error);
}

bool RodPetscLearnedGuess::CheckRows(const warmstart::petsc::LocalRows& rows,
                                     std::string* error) const {
  const PetscInt expected = static_cast<PetscInt>(kJointRows) * model_->num_joints();
  if (rows.global_size != expected) {
    *error = "the system has " + std::to_string(rows.global_size) + " rows, the rod model " +
             std::to_string(model_->num_joints()) + " joints (" + std::to_string(expected) +
             " rows expected; systems with contact rows are not supported)";
    return false;
  }
  if (rows.first_row % kJointRows != 0 || rows.num_local_rows % kJointRows != 0) {
    int rank = 0;
    MPI_Comm_rank(rows.comm, &rank);
    *error = "rank " + std::to_string(rank) + " owns rows " + std::to_string(rows.first_row) +
             " to " + std::to_string(rows.first_row + rows.num_local_rows - 1) +
             ", which split a joint's 6 rows (give every rank whole joints, e.g. with "
             "MatSetSizes of a multiple of 6 local rows)";
    return false;
  }
  if (!has_state_) {
    *error = "no state: call SetOwnedState before every solve";
    return false;
  }
  return true;
}

PetscErrorCode RodPetscLearnedGuess::BuildPlan(const warmstart::petsc::LocalRows& rows) {
  const RodModel& model = *model_;
  PetscFunctionBeginUser;
  PetscCall(DestroyPlan());
  Reset();  // solutions of another layout
  first_joint_ = static_cast<int>(rows.first_row / kJointRows);
  num_own_joints_ = static_cast<int>(rows.num_local_rows / kJointRows);
  std::vector<std::vector<int>> neighbours(model.num_segments());
  for (const Joint& joint : model.joints()) {
    neighbours[joint.a].push_back(joint.b);
    neighbours[joint.b].push_back(joint.a);
  }
  std::vector<int> ends;
  for (int j = first_joint_; j < first_joint_ + num_own_joints_; ++j) {
    ends.push_back(model.joints()[j].a);
    ends.push_back(model.joints()[j].b);
  }
  std::sort(ends.begin(), ends.end());
  ends.erase(std::unique(ends.begin(), ends.end()), ends.end());
  nodes_ = GrowByHops(neighbours, std::move(ends), halo_depth_);
  std::vector<int> local_node(model.num_segments(), -1);
  for (size_t i = 0; i < nodes_.size(); ++i) local_node[nodes_[i]] = static_cast<int>(i);
  // The induced subgraph, in joint order: each node then sums its incoming edges in the serial
  // network's order.
  edges_.clear();
  edge_of_joint_.assign(num_own_joints_, -1);
  for (int j = 0; j < model.num_joints(); ++j) {
    const Joint& joint = model.joints()[j];
    if (local_node[joint.a] >= 0 && local_node[joint.b] >= 0) {
      if (j >= first_joint_ && j < first_joint_ + num_own_joints_) {
        edge_of_joint_[j - first_joint_] = static_cast<int>(edges_.size());
      }
      edges_.push_back(j);
    }
  }
  seen_segments_ = nodes_;
  if (network_.encoding.positions == RodPositionFrame::kRodRelative) {
    for (int s : nodes_) seen_segments_.push_back(model.rods()[segment_rod_[s]].first_segment);
    std::sort(seen_segments_.begin(), seen_segments_.end());
    seen_segments_.erase(std::unique(seen_segments_.begin(), seen_segments_.end()),
                         seen_segments_.end());
  }
  seen_index_.assign(model.num_segments(), -1);
  for (size_t i = 0; i < seen_segments_.size(); ++i) seen_index_[seen_segments_[i]] = static_cast<int>(i);

  // Segment states: a vector over the segment owners, scattered to the seen segments.
  std::vector<PetscInt> indices;
  for (int s : seen_segments_) {
    for (int k = 0; k < kStateSize; ++k) indices.push_back(static_cast<PetscInt>(kStateSize) * s + k);
  }
  IS from = nullptr;
  PetscCall(VecCreateMPI(comm_, static_cast<PetscInt>(kStateSize) * num_owned_segments_,
                         static_cast<PetscInt>(kStateSize) * model.num_segments(), &state_global_));
  PetscCall(VecCreateSeq(PETSC_COMM_SELF, static_cast<PetscInt>(indices.size()), &state_seen_));
  PetscCall(ISCreateGeneral(PETSC_COMM_SELF, static_cast<PetscInt>(indices.size()), indices.data(),
                            PETSC_COPY_VALUES, &from));
  PetscCall(VecScatterCreate(state_global_, from, state_seen_, nullptr, &state_scatter_));
  PetscCall(ISDestroy(&from));
  // Joint rows: the system's layout, scattered to the subgraph's joints.
  indices.clear();
  for (int j : edges_) {
    for (int k = 0; k < kJointRows; ++k) indices.push_back(static_cast<PetscInt>(kJointRows) * j + k);
  }
  PetscCall(VecCreateMPIWithArray(comm_, 1, rows.num_local_rows, rows.global_size, nullptr,
                                  &rows_global_));
  PetscCall(VecCreateMPI(comm_, rows.num_local_rows, rows.global_size, &base_));
  PetscCall(VecCreateSeq(PETSC_COMM_SELF, static_cast<PetscInt>(indices.size()), &rows_seen_));
  PetscCall(ISCreateGeneral(PETSC_COMM_SELF, static_cast<PetscInt>(indices.size()), indices.data(),
                            PETSC_COPY_VALUES, &from));
  PetscCall(VecScatterCreate(base_, from, rows_seen_, nullptr, &rows_scatter_));
  PetscCall(ISDestroy(&from));
  plan_first_row_ = rows.first_row;
  plan_num_rows_ = rows.num_local_rows;
  plan_global_size_ = rows.global_size;
  statistics_.num_subgraph_segments = static_cast<int>(nodes_.size());
  statistics_.num_subgraph_joints = static_cast<int>(edges_.size());
  statistics_.num_own_joints = num_own_joints_;
  PetscFunctionReturn(0);
}

bool RodPetscLearnedGuess::FormGuess(const warmstart::petsc::LocalRows& rows, PetscScalar* guess,
                                     std::string* error) {
  std::string local_error;
  const int local_ok = CheckRows(rows, &local_error) ? 1 : 0;
  int ok = 0;
  MPI_Allreduce(&local_ok, &ok, 1, MPI_INT, MPI_MIN, rows.comm);
  if (!ok) {
    ++statistics_.num_failures;
    *error = local_ok ? "the distributed rod guess failed on another rank" : local_error;
    statistics_.last_error = *error;
    return false;
  }
  std::string invalid;  // why the network cannot take the subgraph
  if (Predict(rows, guess, &invalid) != 0) {
    ++statistics_.num_failures;
    *error = "a PETSc call of the distributed rod guess failed (see PETSc's message)";
    statistics_.last_error = *error;
    return false;
  }
  // ValidateGraph's verdict, agreed on (it needs no further collective call, but all ranks must
  // return alike for the KSPGuess to count one failure).
  const int local_valid = invalid.empty() ? 1 : 0;
  int valid = 0;
  MPI_Allreduce(&local_valid, &valid, 1, MPI_INT, MPI_MIN, rows.comm);
  if (!valid) {
    ++statistics_.num_failures;
    *error = local_valid ? "the distributed rod guess failed on another rank" : invalid;
    statistics_.last_error = *error;
    return false;
  }
  ++statistics_.num_inferences;
  return true;
}

PetscErrorCode RodPetscLearnedGuess::Predict(const warmstart::petsc::LocalRows& rows,
                                             PetscScalar* guess, std::string* invalid) {
  const RodModel& model = *model_;
  const RodEncoding& encoding = network_.encoding;
  PetscFunctionBeginUser;
  auto start = std::chrono::steady_clock::now();
  if (rows.first_row != plan_first_row_ || rows.num_local_rows != plan_num_rows_ ||
      rows.global_size != plan_global_size_) {
    PetscCall(BuildPlan(rows));
  }
  // The seen segments' states.
  PetscScalar* owned = nullptr;
  PetscCall(VecGetArray(state_global_, &owned));
  std::copy(owned_state_.begin(), owned_state_.end(), owned);
  PetscCall(VecRestoreArray(state_global_, &owned));
  PetscCall(VecScatterBegin(state_scatter_, state_global_, state_seen_, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterEnd(state_scatter_, state_global_, state_seen_, INSERT_VALUES, SCATTER_FORWARD));
  // The edge inputs that come from solves: the base guess, or b and its max norm.
  // b is only read (VecPlaceArray takes a non-const array).
  PetscCall(VecPlaceArray(rows_global_, const_cast<PetscScalar*>(rows.rhs)));
  bool with_base = false;   // the base guess is added to the outputs (correction targets)
  bool with_values = false;  // the last six edge inputs come from rows_seen_
  double value_scale = 1.0, output_scale = 1.0;
  if (encoding.target == RodTarget::kCorrectionToPrevious && !history_.empty()) {
    PetscCall(VecCopy(history_.front(), base_));
    with_base = with_values = true;
  } else if (encoding.target == RodTarget::kCorrectionToProjection) {
    // The serial base (RodBaseGuess) is projection(4)'s guess, which is zero before any solution.
    int basis_size = 0;
    PetscCall(warmstart::petsc::ProjectOntoSolutions(rows.op, rows_global_,
                                                     {history_.begin(), history_.end()}, base_,
                                                     &basis_size));
    with_base = with_values = true;
  } else if (encoding.target == RodTarget::kScaledByRhs) {
    PetscReal beta = 0;
    PetscCall(VecNorm(rows_global_, NORM_INFINITY, &beta));
    if (beta > 0 && std::isfinite(beta)) {
      PetscCall(VecCopy(rows_global_, base_));
      value_scale = 1.0 / beta;
      output_scale = beta;
      with_values = true;
    }
  }
  PetscCall(VecResetArray(rows_global_));
  if (with_values) {
    PetscCall(VecScatterBegin(rows_scatter_, base_, rows_seen_, INSERT_VALUES, SCATTER_FORWARD));
    PetscCall(VecScatterEnd(rows_scatter_, base_, rows_seen_, INSERT_VALUES, SCATTER_FORWARD));
  }
  statistics_.exchange_seconds += SecondsSince(start);

  // The subgraph's inputs, each node and edge encoded as EncodeRodGraph does.
  start = std::chrono::steady_clock::now();
  const PetscScalar* state = nullptr;
  PetscCall(VecGetArrayRead(state_seen_, &state));
  auto position = [&](int s) {
    const PetscScalar* p = state + kStateSize * seen_index_[s];
    return Vector3(p[0], p[1], p[2]);
  };
  RodGraph graph;
  graph.num_nodes = static_cast<int>(nodes_.size());
  graph.node_inputs.resize(graph.num_nodes, RodGraph::kNodeInputSize);
  std::vector<int> local_node(model.num_segments(), -1);
  for (int i = 0; i < graph.num_nodes; ++i) {
    const int s = nodes_[i];
    local_node[s] = i;
    const int rod = segment_rod_[s];
    const RodRange& range = model.rods()[rod];
    const PetscScalar* p = state + kStateSize * seen_index_[s];
    const Quaternion q(p[3], p[4], p[5], p[6]);
    const Vector3 origin = encoding.positions == RodPositionFrame::kRodRelative
                               ? position(range.first_segment)
                               : Vector3::Zero();
    graph.node_inputs.row(i) =
        EncodeRodSegment(model, rod, s - range.first_segment, position(s), q, origin, encoding);
  }
  PetscCall(VecRestoreArrayRead(state_seen_, &state));
  const PetscScalar* values = nullptr;
  PetscCall(VecGetArrayRead(rows_seen_, &values));
  graph.edge_inputs.setZero(static_cast<Eigen::Index>(edges_.size()), encoding.edge_input_size());
  for (size_t e = 0; e < edges_.size(); ++e) {
    const Joint& joint = model.joints()[edges_[e]];
    graph.senders.push_back(local_node[joint.a]);
    graph.receivers.push_back(local_node[joint.b]);
    graph.edge_inputs.row(e).head<5>() << joint.rest_darboux.transpose(), joint.young_modulus,
        joint.torsion_modulus;
    if (with_values) {
      for (int k = 0; k < kJointRows; ++k) {
        graph.edge_inputs(e, 5 + k) = value_scale * values[kJointRows * e + k];
      }
    }
  }
  PetscCall(VecRestoreArrayRead(rows_seen_, &values));
  ToNetworkGraph(graph, &graph_);
  const bool valid = gnn::ValidateGraph(*network_.network, graph_, invalid);
  statistics_.encode_seconds += SecondsSince(start);
  if (!valid) PetscFunctionReturn(0);
  start = std::chrono::steady_clock::now();
  network_.network->Predict(graph_, &workspace_, &outputs_);
  statistics_.inference_seconds += SecondsSince(start);

  // The own joints' rows: the outputs (times beta), plus the base guess.
  const PetscScalar* base = nullptr;
  PetscCall(VecGetArrayRead(base_, &base));
  for (int j = 0; j < num_own_joints_; ++j) {
    const int e = edge_of_joint_[j];
    for (int k = 0; k < kJointRows; ++k) {
      guess[kJointRows * j + k] = output_scale * static_cast<double>(outputs_.edge(k, e));
      if (with_base) guess[kJointRows * j + k] += base[kJointRows * j + k];
    }
  }
  PetscCall(VecRestoreArrayRead(base_, &base));
  PetscFunctionReturn(0);
}

void RodPetscLearnedGuess::Observe(const warmstart::petsc::LocalRows& rows,
                                   const PetscScalar* solution) {
  const RodTarget target = network_.encoding.target;
  const size_t capacity = target == RodTarget::kCorrectionToPrevious     ? 1
                          : target == RodTarget::kCorrectionToProjection ? kProjectionHistory
                                                                         : 0;
  // A solution of another layout than the plan's belongs to no guess of it (the KSPGuess only
  // observes solutions of its last guess's layout, so all ranks agree).
  if (capacity == 0 || base_ == nullptr || rows.first_row != plan_first_row_ ||
      rows.num_local_rows != plan_num_rows_ || rows.global_size != plan_global_size_) {
    return;
  }
  Vec slot = nullptr;
  if (history_.size() >= capacity) {
    slot = history_.back();
    history_.pop_back();
  } else if (VecDuplicate(base_, &slot) != 0) {
    return;
  }
  PetscScalar* out = nullptr;
  VecGetArray(slot, &out);
  std::copy(solution, solution + rows.num_local_rows, out);
  VecRestoreArray(slot, &out);
  history_.push_front(slot);
}

PetscErrorCode RodPetscLearnedGuess::Attach(KSPGuess guess) {
  PetscFunctionBeginUser;
  PetscCall(warmstart::petsc::SetLearnedGuessCallback(
      guess, [this](const warmstart::petsc::LocalRows& rows, PetscScalar* out, std::string* error) {
        return FormGuess(rows, out, error);
      }));
  PetscCall(warmstart::petsc::SetLearnedObserveCallback(
      guess, [this](const warmstart::petsc::LocalRows& rows, const PetscScalar* solution) {
        Observe(rows, solution);
      }));
  PetscFunctionReturn(0);
}

}  // namespace rod
