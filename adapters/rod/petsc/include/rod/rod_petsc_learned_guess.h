// The rod network's guess for a rod projection system distributed over MPI ranks: the callbacks
// of the PETSc KSPGuess type "warmstart" with -ksp_guess_warmstart_type learned. Each rank runs the
// network on its own joints and a halo of neighbouring segments and joints as deep as the
// network's receptive field, so that its rows of the guess are the serial network's
// (rod::RodLearnedWarmStart on the whole system) up to float round-off (docs/petsc.md).
//
// Design note.
// - Rows. The system has six rows per joint in the model's joint order (rod after rod, then the
//   junctions: RodModel::joints()), as the rod projection systems without contact rows have. Each
//   rank owns the joints of its rows, so PETSc's row split must give every rank whole joints
//   (a multiple of 6 rows); a split inside a joint is refused with the rank and its rows named.
// - Segments. Each rank owns a contiguous range of segments (PETSc's default split of the
//   segments, owned_segments()) and hands their state to SetOwnedState before every solve. The
//   model (topology, materials, rest pose) is immutable and replicated on every rank.
// - The halo. A GN-block updates an edge from itself and its two nodes and a node from itself and
//   its incoming edges, so after M blocks the output of an edge depends on the nodes within M - 1
//   hops of its two ends. A rank's graph is the subgraph induced by the segments within
//   halo_depth = M - 1 hops (over joints, in either direction) of its joints' segments: a node at
//   the halo's rim misses edges, which spoils its state after block 1 and spreads inwards one hop
//   per block, so after M blocks the spoilt nodes are at least one hop away from the own joints'
//   ends and the own joints' outputs are exact. A multilevel network pools over the whole graph
//   and is refused.
// - The exchange. Two PETSc scatters, built once per layout: the segment states (position and
//   orientation, 7 numbers; with rod-relative positions also the first segment of every rod the
//   rank sees, its origin) from their owners, and the subgraph's joint rows of a vector in the
//   system's layout, for the edge inputs that come from a solve: the base guess of a correction
//   target (the last solution, or ProjectOntoSolutions over the last four with the current
//   operator, formed distributed) or b of the rhs-scaled target (with its max norm all-reduced).
// - The history. Observe keeps every solution it is given (the KSPGuess passes each solve's),
//   as RodBaseGuess keeps the first outer iteration's: give the guess first-iteration systems
//   only, as the serial learned warm start serves only those (MakeLearnedWarmStart).
// - Failures (a refused layout, no state, a graph the network does not take) are agreed on by all
//   ranks before any other collective call, so a failure on one rank returns false on every rank
//   (the KSPGuess then uses zero on all and counts it) and never leaves a rank waiting.
#pragma once

#include <petscksp.h>

#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "gnn/graph.h"
#include "gnn/graph_network.h"
#include "rod/rod_learned_warm_start.h"
#include "rod/rod_model.h"
#include "warmstart_petsc/warm_start_guess.h"

namespace rod {

struct RodPetscGuessOptions {
  /// Hops of the halo around the own joints' segments; -1: the network's receptive field
  /// (num_blocks - 1 for num_blocks >= 1, else 0), the depth at which the rows equal the serial
  /// network's. A shallower halo gives other guesses near the ranks' boundaries (for tests).
  int halo_depth = -1;
  /// False with the field and its allowed range in *error.
  bool IsValid(std::string* error) const;
};

/// What the guess did on this rank.
struct RodPetscGuessStatistics {
  int num_inferences = 0;
  int num_failures = 0;          ///< calls that returned false (here or on another rank)
  int num_subgraph_segments = 0;  ///< segments of this rank's graph (own joints' ends and halo)
  int num_subgraph_joints = 0;    ///< joints of this rank's graph (own and halo)
  int num_own_joints = 0;
  double exchange_seconds = 0;   ///< scatters, the base guess and the reductions (wall, s)
  double encode_seconds = 0;     ///< the subgraph's inputs (s)
  double inference_seconds = 0;  ///< the network (s)
  std::string last_error;
};

class RodPetscLearnedGuess {
 public:
  /// Collective on `comm`. `model` must outlive the guess and be the same on every rank. Null
  /// with *error if the network is missing or multilevel, or the options are invalid. Destroy the
  /// guess before PetscFinalize (it holds PETSc vectors and scatters).
  static std::unique_ptr<RodPetscLearnedGuess> Create(MPI_Comm comm, const RodNetwork& network,
                                                      const RodModel& model,
                                                      const RodPetscGuessOptions& options,
                                                      std::string* error);
  ~RodPetscLearnedGuess();
  RodPetscLearnedGuess(const RodPetscLearnedGuess&) = delete;
  RodPetscLearnedGuess& operator=(const RodPetscLearnedGuess&) = delete;

  /// This rank's segments: [first_owned_segment(), + num_owned_segments()).
  int first_owned_segment() const { return first_segment_; }
  int num_owned_segments() const { return num_owned_segments_; }
  /// The halo depth in use (hops).
  int halo_depth() const { return halo_depth_; }

  /// The state of this rank's segments for the next solve: positions (m, world) and orientations
  /// (unit quaternions), num_owned_segments() each. False with *error (state untouched) for
  /// other sizes.
  bool SetOwnedState(const std::vector<Vector3>& positions,
                     const std::vector<Quaternion>& orientations, std::string* error);
  /// The same from a whole state (every segment), keeping this rank's part.
  bool SetOwnedStateFrom(const RodState& state, std::string* error);

  /// The learned callback's body: writes the rank's rows of the guess. Collective on rows.comm.
  bool FormGuess(const warmstart::petsc::LocalRows& rows, PetscScalar* guess, std::string* error);
  /// The observer's body: keeps the solution for the correction targets' base guess.
  void Observe(const warmstart::petsc::LocalRows& rows, const PetscScalar* solution);
  /// Forgets the observed solutions (a new sequence).
  void Reset();
  /// Installs FormGuess and Observe as the callbacks of `guess` (a KSPGuess of type
  /// "warmstart"; this object must outlive its use).
  PetscErrorCode Attach(KSPGuess guess);

  const RodPetscGuessStatistics& statistics() const { return statistics_; }

 private:
  RodPetscLearnedGuess(MPI_Comm comm, const RodNetwork& network, const RodModel& model);
  bool CheckRows(const warmstart::petsc::LocalRows& rows, std::string* error) const;
  PetscErrorCode BuildPlan(const warmstart::petsc::LocalRows& rows);
  PetscErrorCode DestroyPlan();
  // Writes the guess; *invalid says why the network cannot take the subgraph (guess untouched).
  PetscErrorCode Predict(const warmstart::petsc::LocalRows& rows, PetscScalar* guess,
                         std::string* invalid);

  MPI_Comm comm_;
  RodNetwork network_;
  const RodModel* model_;
  int halo_depth_ = 0;
  int first_segment_ = 0, num_owned_segments_ = 0;
  std::vector<int> segment_rod_;  // rod of each segment
  // The owned state, 7 numbers per owned segment (x, y, z, w, qx, qy, qz).
  std::vector<PetscScalar> owned_state_;
  bool has_state_ = false;

  // The plan of the current layout.
  PetscInt plan_first_row_ = -1, plan_num_rows_ = -1, plan_global_size_ = -1;
  int first_joint_ = 0, num_own_joints_ = 0;
  std::vector<int> nodes_;          // the subgraph's segments, ascending
  std::vector<int> edges_;          // the subgraph's joints, ascending
  std::vector<int> edge_of_joint_;  // local edge of each own joint
  std::vector<int> seen_segments_;  // nodes_ and (rod-relative) the rods' first segments
  std::vector<int> seen_index_;     // position in seen_segments_ by segment, -1 if not seen
  Vec state_global_ = nullptr, state_seen_ = nullptr;
  VecScatter state_scatter_ = nullptr;
  Vec rows_global_ = nullptr;  // the system's layout, array placed (b or the base guess)
  Vec rows_seen_ = nullptr;    // 6 per subgraph joint
  VecScatter rows_scatter_ = nullptr;
  Vec base_ = nullptr;         // the base guess, the system's layout
  std::deque<Vec> history_;    // observed solutions, newest first

  gnn::Graph graph_;
  gnn::InferenceWorkspace workspace_;
  gnn::GraphOutputs outputs_;
  RodPetscGuessStatistics statistics_;
};

}  // namespace rod
