// The projection system S dlambda = b of one XPBD outer iteration, S = J M^-1 J^T + alpha_tilde,
// over any set of constraint rows (joints, contacts, junctions), as a warmstart::LinearOperator:
// dense blocks, a CSR matrix for the solvers that need entries, and a matrix-free form that
// applies J, M^-1 and J^T without forming S.
//
// Design note. The unknowns are grouped into constraint blocks of 1 to 6 rows, each acting on
// one or two segments (a joint: 6 rows on its two segments; a ground contact: 1 row on one
// segment; a rod-rod contact: 1 row on two). Two blocks couple when they share a movable
// segment; S then has the dense block
//   S_ik = sum over shared segments s of J_i,s W_s J_k,s^T      (W_s the 6x6 inverse mass),
// and the diagonal block D_i = sum_s J_i,s W_s J_i,s^T + alpha_tilde_i. SetStructure takes the
// blocks, finds the couplings and lays out the CSR pattern (it allocates, so it runs only when
// rows appear or vanish); Assemble fills the values in place (no allocation) through precomputed
// offsets. Sparse-sparse products and setFromTriplets are never used in the step: at N = 1000
// the prototype measured 669 us for setFromTriplets and 1966 us for Eigen's J M^-1 J^T against
// 29 us for writing the blocks into a known pattern. Blocks are stored padded to 6x6, the rows
// beyond a block's size zero, so that every kernel is a fixed-size 6x6 product.
//
// The joints of the model, in joint order, are the chain special case: only consecutive joints
// share a segment, S is block tridiagonal (IsBlockTridiagonal) and diagonal_blocks() /
// upper_blocks() give the bands to the linear-time chain solver. Every block has a key (its
// kind and the indices that name it, see ConstraintKey) exposed as the operator's layout(), so
// warm starts carry values from one system to the next by constraint identity.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "rod/rod_model.h"
#include "rod/step_context.h"
#include "rod/step_options.h"
#include "warmstart/linear_operator.h"
#include "warmstart/linear_solver.h"

namespace rod {

/// What a block of constraint rows is.
enum class ConstraintKind : std::uint8_t {
  kJoint = 1,          ///< first = joint index.
  kGroundContact = 2,  ///< first = segment, feature = end point.
  kRodContact = 3,     ///< first, second = the two segments (first < second).
  kJunction = 4,       ///< first = junction index.
};

/// The identity of a block of rows across steps, packed into a 64-bit key: the kind (4 bits), a
/// feature (4 bits, e.g. which end of a segment) and two indices of 28 bits each (up to 2.6e8
/// segments or joints).
struct ConstraintKey {
  ConstraintKind kind = ConstraintKind::kJoint;
  std::uint32_t first = 0;
  std::uint32_t second = 0;
  std::uint8_t feature = 0;
  std::uint64_t Pack() const;
  static ConstraintKey Unpack(std::uint64_t key);
};

/// One block of constraint rows: `size` rows acting on segments a and b (b = -1: the world, e.g.
/// the ground), with the compliance of each row and bounds on its accumulated multiplier.
struct ConstraintBlock {
  int size = 6;     ///< 1..6 rows.
  int segment_a = 0;
  int segment_b = -1;
  ConstraintKey key;
  /// alpha per row before time scaling (rows 0..size-1), in the units of the row (joints:
  /// Joint::compliance).
  Vector6 compliance = Vector6::Zero();
  /// Bounds on the accumulated multiplier lambda of each row (a unilateral contact: [0, inf)).
  Vector6 lower = Vector6::Constant(-std::numeric_limits<double>::infinity());
  Vector6 upper = Vector6::Constant(std::numeric_limits<double>::infinity());
  bool IsBounded() const;
};

/// The model's joints as 6-row blocks in joint order (keys kJoint, j): the chain system.
std::vector<ConstraintBlock> JointBlocks(const RodModel& model);

class ProjectionSystem final : public warmstart::LinearOperator {
 public:
  /// Sets the rows and the couplings, and lays out the CSR pattern unless matrix-free
  /// (allocates). Segment indices must be valid for `model` (checked; aborts on a bug). The
  /// pattern and the layout change only here (pattern_version() counts the calls).
  void SetStructure(const std::vector<ConstraintBlock>& blocks, const RodModel& model,
                    OperatorForm form);
  /// SetStructure(JointBlocks(model), model, form).
  void Initialize(const RodModel& model, OperatorForm form);

  /// Fills the blocks (and, unless matrix-free, the CSR values) from per-block Jacobians (6x6,
  /// rows 0..size-1 used, columns (dx, dphi) of segment a resp. b), per-segment inverse masses
  /// and the time step h (alpha_tilde = alpha / h^2). The vectors are referenced by the
  /// matrix-free apply and must outlive the following solves. Does not allocate.
  void Assemble(const std::vector<Matrix6>& jacobians_a, const std::vector<Matrix6>& jacobians_b,
                const std::vector<Matrix6>& inverse_masses, double time_step_in_seconds);

  /// Assemble for the blocks from `first_block` on only (their diagonal blocks, couplings and
  /// CSR entries): the earlier blocks keep the values of the last Assemble, so their Jacobians
  /// must not have changed since. For the active-set loop, whose updates change the contact
  /// blocks (after the joints') and not the joints'. A full Assemble when the structure, the
  /// masses' vector or h changed since the last one, or it was not finite. Does not allocate.
  void ReassembleFrom(int first_block, const std::vector<Matrix6>& jacobians_a,
                      const std::vector<Matrix6>& jacobians_b,
                      const std::vector<Matrix6>& inverse_masses, double time_step_in_seconds);

  /// Replaces block `block`'s compliance (rows 0..size-1) without changing the structure; the
  /// next Assemble (or ReassembleFrom a block up to it) uses it.
  void set_block_compliance(int block, const Vector6& compliance);

  int rows() const override { return num_rows_; }
  int cols() const override { return num_rows_; }
  void Apply(const Eigen::Ref<const warmstart::Vector>& x,
             Eigen::Ref<warmstart::Vector> y) const override;
  bool Diagonal(warmstart::Vector* diagonal) const override;
  bool BlockDiagonal(int block_size, std::vector<warmstart::Matrix>* blocks) const override;
  const warmstart::SparseMatrix* sparse_matrix() const override;
  /// The blocks' values (every form keeps them), not only the CSR copy; checked by each Assemble
  /// (and SetStructure), so repeated solves of the same values do not scan them again.
  bool AllEntriesFinite() const override;
  const warmstart::UnknownLayout* layout() const override { return &layout_; }

  OperatorForm form() const { return form_; }
  int num_blocks() const { return static_cast<int>(blocks_.size()); }
  const std::vector<ConstraintBlock>& blocks() const { return blocks_; }
  /// Row of the first unknown of block i (layout().block_offsets[i]).
  int block_offset(int block) const { return layout_.block_offsets[block]; }
  int pattern_version() const { return pattern_version_; }
  /// Some row has a finite bound (see CorrectionBounds).
  bool HasBounds() const { return has_bounds_; }
  /// The bounds of the correction dlambda for the current multipliers: lower - lambda and
  /// upper - lambda per row (infinite where unbounded).
  void CorrectionBounds(const warmstart::Vector& multipliers, warmstart::Bounds* bounds) const;

  /// Every block has 6 rows and only consecutive blocks couple (a set of chains).
  bool IsBlockTridiagonal() const { return block_tridiagonal_; }
  /// D_i, the diagonal blocks (padded to 6x6).
  const std::vector<Matrix6>& diagonal_blocks() const { return diagonal_blocks_; }
  /// Block tridiagonal only: U_i = S_{i,i+1} (num_blocks - 1 of them; zero where blocks i and
  /// i+1 do not couple).
  const std::vector<Matrix6>& upper_blocks() const { return upper_blocks_; }
  /// The couplings S_ik, i < k: blocks i and k share a movable segment (any structure).
  int num_couplings() const { return static_cast<int>(couplings_.size()); }
  int coupling_first(int c) const { return couplings_[c].i; }
  int coupling_second(int c) const { return couplings_[c].k; }
  /// The values S_ik of every coupling (padded to 6x6), filled by Assemble.
  const std::vector<Matrix6>& coupling_blocks() const { return coupling_blocks_; }
  /// Per movable segment that two or more blocks act on, those blocks (ascending): the cliques
  /// of the block graph, from which a solver can tell a tree structure from one with loops.
  const std::vector<std::vector<int>>& shared_segment_blocks() const {
    return shared_segment_blocks_;
  }
  /// alpha_tilde per row.
  const Eigen::VectorXd& scaled_compliance() const { return scaled_compliance_; }

  /// The step's context (model, iterate, outer iteration) for warm starts that need the state
  /// behind the system (a learned guess); set by the step before each solve.
  void set_context(const RodStepContext& context) { context_ = context; }
  const RodStepContext& context() const { return context_; }

 private:
  // The values of the blocks from first_block on and of their couplings (k >= first_block).
  bool BlocksFinite(int first_block = 0) const;
  void AssembleFrom(int first_block, const std::vector<Matrix6>& jacobians_a,
                    const std::vector<Matrix6>& jacobians_b,
                    const std::vector<Matrix6>& inverse_masses, double time_step_in_seconds);
  // A coupling S_ik (i < k) through one or two shared segments.
  struct Coupling {
    int i = 0, k = 0;
    int num_shared = 0;
    int segment[2] = {0, 0};
    bool side_of_i_is_b[2] = {false, false};  // which Jacobian of block i acts on the segment
    bool side_of_k_is_b[2] = {false, false};
  };
  double Entry(int row, int col) const;
  int FindCoupling(int i, int k) const;  // index into couplings_ with (min, max) = (i, k), or -1

  OperatorForm form_ = OperatorForm::kAssembled;
  std::vector<ConstraintBlock> blocks_;
  warmstart::UnknownLayout layout_;
  int num_rows_ = 0;
  int pattern_version_ = 0;
  bool all_six_ = true;  // every block has 6 rows: the unknowns are x.segment<6>(6 i)
  bool block_tridiagonal_ = true;
  bool has_bounds_ = false;
  std::vector<Coupling> couplings_;
  std::vector<std::vector<int>> shared_segment_blocks_;
  // Per block: couplings with a later block (ascending k) and with an earlier one (ascending i).
  std::vector<std::vector<int>> upper_couplings_, lower_couplings_;
  std::vector<Matrix6> diagonal_blocks_, coupling_blocks_, upper_blocks_;
  Eigen::VectorXd scaled_compliance_;
  bool entries_finite_ = true;  // BlocksFinite() of the last Assemble or SetStructure
  // What the last full Assemble was of (ReassembleFrom's check): the structure, h, the masses.
  int assembled_version_ = -1;
  double assembled_h_ = 0;
  const std::vector<Matrix6>* assembled_inverse_masses_ = nullptr;
  std::vector<int> block_of_row_;
  warmstart::SparseMatrix matrix_;
  // Where a block's columns start inside a CSR row, relative to the row's first entry (the same
  // for every row of a block row): the diagonal block in block i's rows, coupling c's block in
  // the rows of its i (S_ik) and in the rows of its k (S_ki = S_ik^T).
  std::vector<int> diagonal_position_, coupling_position_in_i_, coupling_position_in_k_;
  // Matrix-free apply: referenced data and scratch (per segment 6-vectors).
  const std::vector<Matrix6>* jacobians_a_ = nullptr;
  const std::vector<Matrix6>* jacobians_b_ = nullptr;
  const std::vector<Matrix6>* inverse_masses_ = nullptr;
  mutable std::vector<Vector6> segment_work_;
  RodStepContext context_;
};

}  // namespace rod
