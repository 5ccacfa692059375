// The classical guesses every learned guess is compared with: zero, the previous solution,
// polynomial extrapolation of the last solutions, and projection onto their span (Fischer), and
// the composites that combine guesses: per outer iteration, and the best of several (Galerkin).
//
// Design note. The history-based guesses remember each solution with the layout of its system
// (unknown_layout.h). When the next system has the same blocks the solution is used as it is;
// when blocks were added, removed or reordered (contacts appearing and vanishing) it is carried
// over block by block by key, new blocks starting from zero; a system without a layout must have
// the same size, or the history is not used (the zero guess, as after Reset).
#pragma once

#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "warmstart/option_schema.h"
#include "warmstart/unknown_layout.h"
#include "warmstart/warm_start.h"

namespace warmstart {

/// The canonical guess x0 = 0.
class ZeroWarmStart final : public WarmStart {
 public:
  std::string Name() const override { return "zero"; }

 protected:
  void DoPredictGuess(const LinearOperator&, const Vector&, Vector* guess) override;
  bool DoHasInformedGuess(int) const override { return false; }
};

/// x0 = the last observed solution, carried over by key when the blocks changed (zero before the
/// first, or when it cannot be carried over).
class PreviousSolutionWarmStart final : public WarmStart {
 public:
  std::string Name() const override { return "previous"; }
  /// Of the last prediction: blocks of the system, and how many were carried over from the
  /// previous solution (the others started from zero). Both 0 if the system had no layout.
  int last_num_blocks() const { return last_num_blocks_; }
  int last_num_matched_blocks() const { return last_num_matched_blocks_; }

 protected:
  void DoPredictGuess(const LinearOperator& op, const Vector& rhs, Vector* guess) override;
  void DoObserveSolution(const LinearOperator& op, const Vector& rhs,
                         const Vector& solution) override;
  void DoReset() override;
  bool DoHasInformedGuess(int size) const override;

 private:
  KeyedSolution previous_;
  LayoutMap map_;
  Vector scratch_;
  int last_num_blocks_ = 0;
  int last_num_matched_blocks_ = 0;
};

/// Polynomial extrapolation through the last order+1 solutions, as if they were sampled at equal
/// steps: order 1 gives 2 x1 - x2, order 2 gives 3 x1 - 3 x2 + x3 (x1 the newest). With fewer
/// solutions observed (or fewer that carry over to the current system) it uses the highest order
/// the history allows.
class ExtrapolationWarmStart final : public WarmStart {
 public:
  /// `order` in {1, 2}; anything else is clamped to that range.
  explicit ExtrapolationWarmStart(int order = 1);
  std::string Name() const override;
  int order() const { return order_; }

 protected:
  void DoPredictGuess(const LinearOperator& op, const Vector& rhs, Vector* guess) override;
  void DoObserveSolution(const LinearOperator& op, const Vector& rhs,
                         const Vector& solution) override;
  void DoReset() override;
  bool DoHasInformedGuess(int size) const override;

 private:
  int order_;
  std::deque<KeyedSolution> history_;  // newest first
  LayoutMap map_;
  Vector scratch_[3];
};

/// Projection onto the span of the last k solutions (Fischer 1998; PETSc's KSPGUESSFISCHER): the
/// guess is the A-orthogonal projection of the unknown solution x* onto span{x_1..x_k}, which needs
/// only b because u' A x* = u' b. The stored solutions are made A-orthonormal by modified
/// Gram-Schmidt with the current A at every prediction (k operator applies), since A changes from
/// system to system in a simulation; nearly dependent directions are dropped. The result is the
/// best guess in the A-norm that the span offers, so it is never worse than zero in that norm.
class ProjectionWarmStart final : public WarmStart {
 public:
  /// `max_num_vectors` >= 1 solutions are kept (older ones are dropped first).
  explicit ProjectionWarmStart(int max_num_vectors = 4);
  std::string Name() const override;
  int max_num_vectors() const { return max_num_vectors_; }
  /// Size of the A-orthonormal basis of the last prediction (dependent directions dropped).
  int last_basis_size() const { return last_basis_size_; }

 protected:
  void DoPredictGuess(const LinearOperator& op, const Vector& rhs, Vector* guess) override;
  void DoObserveSolution(const LinearOperator& op, const Vector& rhs,
                         const Vector& solution) override;
  void DoReset() override;
  bool DoHasInformedGuess(int size) const override;

 private:
  int max_num_vectors_;
  int last_basis_size_ = 0;
  std::deque<KeyedSolution> history_;  // newest first
  LayoutMap map_;
  std::vector<Vector> scratch_;  // remapped solutions, one per stored one
  std::vector<const Vector*> directions_;
  Matrix basis_, applied_basis_;  // n x k workspaces: U and A U
};

/// The guesses of several warm starts combined into the best guess their span offers in the
/// A-norm (a Galerkin projection, like ProjectionWarmStart but over the members' guesses): never
/// worse in that norm than any member, at one operator apply per member on top of the members'
/// own cost. For example a learned guess with projection(4): the network supplies what the
/// history cannot, the history what the network gets wrong. Members are not owned; observations
/// and resets are passed on to each.
class GalerkinCombinationWarmStart final : public WarmStart {
 public:
  explicit GalerkinCombinationWarmStart(std::vector<WarmStart*> members);
  std::string Name() const override;
  /// Directions kept in the last prediction (zero or dependent guesses are dropped).
  int last_basis_size() const { return last_basis_size_; }

 protected:
  void DoPredictGuess(const LinearOperator& op, const Vector& rhs, Vector* guess) override;
  void DoObserveSolution(const LinearOperator& op, const Vector& rhs,
                         const Vector& solution) override;
  void DoReset() override;
  bool DoHasInformedGuess(int size) const override;

 private:
  std::vector<WarmStart*> members_;
  std::vector<Vector> member_guesses_;
  std::vector<const Vector*> directions_;
  Matrix basis_, applied_basis_;
  int last_basis_size_ = 0;
};

/// One warm start per outer iteration of a nonlinear solve (e.g. the outer iterations of an XPBD
/// step): slot k serves outer iteration k, the last slot every later one, selected by
/// BeginOuterIteration. "previous" in slot k thus means the last step's solution of the same outer
/// iteration, whose system resembles this one: a step's corrections shrink by orders of magnitude
/// from one outer iteration to the next, so one shared history would mix them. A learned guess
/// goes in slot 0 with classical ones after it. Owns its slots; each observes only the solutions
/// of the systems it predicted for.
class OuterIterationWarmStart final : public WarmStart {
 public:
  /// `slots` must not be empty and hold no null entry.
  explicit OuterIterationWarmStart(std::vector<std::unique_ptr<WarmStart>> slots);
  /// The slots' common name, or "<slot 0>, later <slot 1>" (e.g. "learned(rod), later zero").
  std::string Name() const override;
  int num_slots() const { return static_cast<int>(slots_.size()); }
  WarmStart& slot(int k) { return *slots_[k]; }
  const WarmStart& slot(int k) const { return *slots_[k]; }
  int current_slot() const { return current_; }

 protected:
  void DoPredictGuess(const LinearOperator& op, const Vector& rhs, Vector* guess) override;
  void DoObserveSolution(const LinearOperator& op, const Vector& rhs,
                         const Vector& solution) override;
  void DoReset() override;
  bool DoHasInformedGuess(int size) const override;
  void DoBeginOuterIteration(int outer_iteration) override;

 private:
  std::vector<std::unique_ptr<WarmStart>> slots_;
  int current_ = 0;
};

/// A direction whose A-norm shrinks below this fraction of its original A-norm during the
/// A-orthogonalisation of ProjectOntoSpan is numerically in the span of the others and is dropped:
/// keeping it would divide by a norm that is mostly rounding error. (Public so that other
/// implementations of the projection, such as the PETSc plugin's, apply the same rule.)
inline constexpr double kProjectionDependenceThreshold = 1e-10;

/// Writes into `guess` the A-orthogonal projection of the solution of A x = b onto the span of
/// `directions` (null or wrongly sized entries skipped), using u' A x* = u' b: modified
/// Gram-Schmidt in the A inner product, twice, dropping nearly dependent directions. `basis` and
/// `applied_basis` are workspaces (U and A U). Returns the size of the basis used.
int ProjectOntoSpan(const LinearOperator& op, const Vector& rhs,
                    const std::vector<const Vector*>& directions, Matrix* basis,
                    Matrix* applied_basis, Vector* guess);

enum class WarmStartType { kZero, kPrevious, kExtrapolation, kProjection };

const char* WarmStartTypeToString(WarmStartType type);
/// Parses "zero", "previous", "extrapolation", "projection"; false if unknown.
bool ParseWarmStartType(const std::string& name, WarmStartType* type);

/// The types in documentation order.
const std::vector<WarmStartType>& AllWarmStartTypes();

struct ClassicalWarmStartOptions {
  WarmStartType type = WarmStartType::kZero;
  int extrapolation_order = 1;      ///< {1, 2}; extrapolation only.
  int projection_num_vectors = 4;   ///< [1, 64]; projection only.
  SafeguardOptions safeguard;
  /// ClassicalWarmStartSchema().Validate with no key prefix.
  bool IsValid(std::string* error) const;
};

/// The declared fields (keys "type", "extrapolation_order", "projection_num_vectors",
/// "energy_optimal_scaling"), each order and count checked only for its type.
const OptionSchema<ClassicalWarmStartOptions>& ClassicalWarmStartSchema();

/// Creates a classical warm start; nullptr (with `error` set) for invalid options.
std::unique_ptr<WarmStart> CreateClassicalWarmStart(const ClassicalWarmStartOptions& options,
                                                    std::string* error);

/// An OuterIterationWarmStart whose slots 0..num_slots-1 are each a fresh classical warm start
/// of `options` (nullptr with `error` for invalid options or num_slots < 1).
std::unique_ptr<OuterIterationWarmStart> CreateOuterIterationWarmStart(
    const ClassicalWarmStartOptions& options, int num_slots, std::string* error);

}  // namespace warmstart
