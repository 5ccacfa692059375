// Zero, previous-solution, extrapolation and projection (Fischer) warm starts.
#include "warmstart/classical_warm_starts.h"

#include "warmstart/enum_names.h"

#include <algorithm>
#include <cmath>

namespace warmstart {
namespace {

// Pushes the newest solution, reusing the oldest entry's storage once the history is full. A
// solution without keys cannot be carried over to a system of another size, so the history is
// dropped when such a solution changes the size.
void PushHistory(const Vector& solution, const UnknownLayout* layout, int capacity,
                 std::deque<KeyedSolution>* history) {
  if (!history->empty()) {
    const KeyedSolution& newest = history->front();
    const bool keyed = layout != nullptr && newest.has_layout;
    if (!keyed && newest.values.size() != solution.size()) history->clear();
  }
  if (static_cast<int>(history->size()) == capacity) {
    KeyedSolution recycled = std::move(history->back());
    history->pop_back();
    recycled.Assign(solution, layout);
    history->push_front(std::move(recycled));
  } else {
    history->emplace_front();
    history->front().Assign(solution, layout);
  }
}

// Informed for a system of `size` unknowns if the newest solution fits it directly or by keys.
bool HistoryFits(const std::deque<KeyedSolution>& history, int size) {
  if (history.empty()) return false;
  const KeyedSolution& newest = history.front();
  return newest.has_layout ? newest.values.size() > 0 : newest.values.size() == size;
}

}  // namespace

void ZeroWarmStart::DoPredictGuess(const LinearOperator&, const Vector&, Vector* guess) {
  guess->setZero();
}

void PreviousSolutionWarmStart::DoPredictGuess(const LinearOperator& op, const Vector&,
                                               Vector* guess) {
  const UnknownLayout* layout = op.layout();
  last_num_blocks_ = layout != nullptr ? layout->num_blocks() : 0;
  last_num_matched_blocks_ = 0;
  if (previous_.values.size() == 0 && !previous_.has_layout) return;
  const Vector* recalled = RecallSolution(previous_, layout, op.rows(), &map_, &scratch_,
                                          &last_num_matched_blocks_);
  if (recalled != nullptr) *guess = *recalled;
}

void PreviousSolutionWarmStart::DoObserveSolution(const LinearOperator& op, const Vector&,
                                                  const Vector& solution) {
  previous_.Assign(solution, op.layout());
}

void PreviousSolutionWarmStart::DoReset() {
  previous_ = KeyedSolution();
  last_num_blocks_ = last_num_matched_blocks_ = 0;
}

bool PreviousSolutionWarmStart::DoHasInformedGuess(int size) const {
  return previous_.has_layout ? previous_.values.size() > 0 : previous_.values.size() == size;
}

ExtrapolationWarmStart::ExtrapolationWarmStart(int order) : order_(std::clamp(order, 1, 2)) {}

std::string ExtrapolationWarmStart::Name() const {
  return "extrapolation(" + std::to_string(order_) + ")";
}

void ExtrapolationWarmStart::DoPredictGuess(const LinearOperator& op, const Vector&,
                                            Vector* guess) {
  // The newest solutions that carry over to this system, newest first.
  const Vector* recalled[3] = {nullptr, nullptr, nullptr};
  int available = 0;
  const int wanted = std::min(order_ + 1, static_cast<int>(history_.size()));
  for (int k = 0; k < wanted; ++k) {
    recalled[k] = RecallSolution(history_[k], op.layout(), op.rows(), &map_, &scratch_[k]);
    if (recalled[k] == nullptr) break;
    ++available;
  }
  if (available == 0) return;
  const int order = std::min(order_, available - 1);
  if (order == 0) {
    *guess = *recalled[0];
  } else if (order == 1) {
    *guess = 2.0 * *recalled[0] - *recalled[1];
  } else {
    *guess = 3.0 * *recalled[0] - 3.0 * *recalled[1] + *recalled[2];
  }
}

void ExtrapolationWarmStart::DoObserveSolution(const LinearOperator& op, const Vector&,
                                               const Vector& solution) {
  PushHistory(solution, op.layout(), order_ + 1, &history_);
}

void ExtrapolationWarmStart::DoReset() { history_.clear(); }

bool ExtrapolationWarmStart::DoHasInformedGuess(int size) const {
  return HistoryFits(history_, size);
}

ProjectionWarmStart::ProjectionWarmStart(int max_num_vectors)
    : max_num_vectors_(std::max(1, max_num_vectors)) {}

std::string ProjectionWarmStart::Name() const {
  return "projection(" + std::to_string(max_num_vectors_) + ")";
}

int ProjectOntoSpan(const LinearOperator& op, const Vector& rhs,
                    const std::vector<const Vector*>& directions, Matrix* basis,
                    Matrix* applied_basis, Vector* guess) {
  const int n = op.rows();
  basis->resize(n, static_cast<Eigen::Index>(directions.size()));
  applied_basis->resize(n, static_cast<Eigen::Index>(directions.size()));
  int m = 0;
  for (const Vector* direction : directions) {
    if (direction == nullptr || direction->size() != n) continue;
    auto u = basis->col(m);
    auto au = applied_basis->col(m);
    u = *direction;
    op.Apply(u, au);
    const double original_energy = u.dot(au);
    if (!(original_energy > 0.0) || !std::isfinite(original_energy)) continue;
    // Modified Gram-Schmidt in the A inner product, twice ("twice is enough", Kahan/Parlett).
    for (int pass = 0; pass < 2; ++pass) {
      for (int j = 0; j < m; ++j) {
        const double c = basis->col(j).dot(au);
        u.noalias() -= c * basis->col(j);
        au.noalias() -= c * applied_basis->col(j);
      }
    }
    const double energy = u.dot(au);
    if (!(energy > kProjectionDependenceThreshold * original_energy)) continue;
    const double inverse_norm = 1.0 / std::sqrt(energy);
    u *= inverse_norm;
    au *= inverse_norm;
    ++m;
  }
  // x0 = sum_j u_j (u_j' A x*) = sum_j u_j (u_j' b): the A-orthogonal projection of x*.
  guess->setZero(n);
  for (int j = 0; j < m; ++j) guess->noalias() += basis->col(j).dot(rhs) * basis->col(j);
  return m;
}

void ProjectionWarmStart::DoPredictGuess(const LinearOperator& op, const Vector& rhs,
                                         Vector* guess) {
  last_basis_size_ = 0;
  directions_.clear();
  scratch_.resize(history_.size());
  for (size_t k = 0; k < history_.size(); ++k) {
    const Vector* recalled =
        RecallSolution(history_[k], op.layout(), op.rows(), &map_, &scratch_[k]);
    if (recalled != nullptr) directions_.push_back(recalled);
  }
  if (directions_.empty()) return;
  last_basis_size_ = ProjectOntoSpan(op, rhs, directions_, &basis_, &applied_basis_, guess);
}

bool ProjectionWarmStart::DoHasInformedGuess(int size) const {
  return HistoryFits(history_, size);
}

GalerkinCombinationWarmStart::GalerkinCombinationWarmStart(std::vector<WarmStart*> members)
    : members_(std::move(members)) {}

std::string GalerkinCombinationWarmStart::Name() const {
  std::string name = "galerkin(";
  for (size_t k = 0; k < members_.size(); ++k) {
    name += (k > 0 ? "+" : "") + members_[k]->Name();
  }
  return name + ")";
}

void GalerkinCombinationWarmStart::DoPredictGuess(const LinearOperator& op, const Vector& rhs,
                                                  Vector* guess) {
  member_guesses_.resize(members_.size());
  directions_.clear();
  for (size_t k = 0; k < members_.size(); ++k) {
    members_[k]->PredictGuess(op, rhs, &member_guesses_[k]);
    if (member_guesses_[k].size() == op.rows() && member_guesses_[k].squaredNorm() > 0) {
      directions_.push_back(&member_guesses_[k]);
    }
  }
  last_basis_size_ = ProjectOntoSpan(op, rhs, directions_, &basis_, &applied_basis_, guess);
}

void GalerkinCombinationWarmStart::DoObserveSolution(const LinearOperator& op, const Vector& rhs,
                                                     const Vector& solution) {
  for (WarmStart* member : members_) member->ObserveSolution(op, rhs, solution);
}

void GalerkinCombinationWarmStart::DoReset() {
  for (WarmStart* member : members_) member->Reset();
  last_basis_size_ = 0;
}

bool GalerkinCombinationWarmStart::DoHasInformedGuess(int size) const {
  for (const WarmStart* member : members_) {
    if (member->HasInformedGuess(size)) return true;
  }
  return false;
}

void ProjectionWarmStart::DoObserveSolution(const LinearOperator& op, const Vector&,
                                            const Vector& solution) {
  PushHistory(solution, op.layout(), max_num_vectors_, &history_);
}

OuterIterationWarmStart::OuterIterationWarmStart(std::vector<std::unique_ptr<WarmStart>> slots)
    : slots_(std::move(slots)) {}

std::string OuterIterationWarmStart::Name() const {
  if (slots_.empty()) return "none";
  const std::string first = slots_.front()->Name();
  if (slots_.size() == 1) return first;
  const std::string later = slots_[1]->Name();
  bool all_first = true, later_alike = true;
  for (size_t k = 1; k < slots_.size(); ++k) {
    all_first = all_first && slots_[k]->Name() == first;
    later_alike = later_alike && slots_[k]->Name() == later;
  }
  if (all_first) return first;
  if (later_alike) return first + ", later " + later;
  std::string name = first;
  for (size_t k = 1; k < slots_.size(); ++k) name += ", then " + slots_[k]->Name();
  return name;
}

void OuterIterationWarmStart::DoBeginOuterIteration(int outer_iteration) {
  current_ = std::clamp(outer_iteration, 0, static_cast<int>(slots_.size()) - 1);
  slots_[current_]->BeginOuterIteration(outer_iteration);
}

void OuterIterationWarmStart::DoPredictGuess(const LinearOperator& op, const Vector& rhs,
                                             Vector* guess) {
  slots_[current_]->PredictGuess(op, rhs, guess);
}

void OuterIterationWarmStart::DoObserveSolution(const LinearOperator& op, const Vector& rhs,
                                                const Vector& solution) {
  slots_[current_]->ObserveSolution(op, rhs, solution);
}

void OuterIterationWarmStart::DoReset() {
  for (auto& slot : slots_) slot->Reset();
  current_ = 0;
}

bool OuterIterationWarmStart::DoHasInformedGuess(int size) const {
  return slots_[current_]->HasInformedGuess(size);
}

void ProjectionWarmStart::DoReset() {
  history_.clear();
  last_basis_size_ = 0;
}

const char* WarmStartTypeToString(WarmStartType type) {
  switch (type) {
    case WarmStartType::kZero: return "zero";
    case WarmStartType::kPrevious: return "previous";
    case WarmStartType::kExtrapolation: return "extrapolation";
    case WarmStartType::kProjection: return "projection";
  }
  return "unknown";
}

const std::vector<WarmStartType>& AllWarmStartTypes() {
  static const std::vector<WarmStartType> types = {WarmStartType::kZero, WarmStartType::kPrevious,
                                                   WarmStartType::kExtrapolation,
                                                   WarmStartType::kProjection};
  return types;
}

bool ParseWarmStartType(const std::string& name, WarmStartType* type) {
  for (WarmStartType candidate : AllWarmStartTypes()) {
    if (name == WarmStartTypeToString(candidate)) {
      *type = candidate;
      return true;
    }
  }
  return false;
}

const OptionSchema<ClassicalWarmStartOptions>& ClassicalWarmStartSchema() {
  using Options = ClassicalWarmStartOptions;
  static const OptionSchema<Options> schema = [] {
    OptionSchema<Options> s;
    s.Choice<WarmStartType>("type", AllWarmStartTypes(), WarmStartTypeToString,
                            [](Options& o) -> WarmStartType& { return o.type; },
                            "the guess: zero, the previous solution, extrapolation, projection");
    s.Integer("extrapolation_order", 1, 2, [](Options& o) -> int& { return o.extrapolation_order; },
              "polynomial order through the last order + 1 solutions")
        .When([](const Options& o) { return o.type == WarmStartType::kExtrapolation; });
    s.Integer("projection_num_vectors", 1, 64,
              [](Options& o) -> int& { return o.projection_num_vectors; },
              "solutions kept for the projection")
        .When([](const Options& o) { return o.type == WarmStartType::kProjection; });
    s.Boolean("energy_optimal_scaling",
              [](Options& o) -> bool& { return o.safeguard.energy_optimal_scaling; },
              "rescale every guess by the energy-optimal factor");
    return s;
  }();
  return schema;
}

bool ClassicalWarmStartOptions::IsValid(std::string* error) const {
  return ClassicalWarmStartSchema().Validate(*this, "", error);
}

std::unique_ptr<OuterIterationWarmStart> CreateOuterIterationWarmStart(
    const ClassicalWarmStartOptions& options, int num_slots, std::string* error) {
  if (num_slots < 1) {
    if (error != nullptr) *error = "num_slots = " + std::to_string(num_slots) + " must be >= 1";
    return nullptr;
  }
  std::vector<std::unique_ptr<WarmStart>> slots;
  for (int k = 0; k < num_slots; ++k) {
    slots.push_back(CreateClassicalWarmStart(options, error));
    if (slots.back() == nullptr) return nullptr;
  }
  return std::make_unique<OuterIterationWarmStart>(std::move(slots));
}

std::unique_ptr<WarmStart> CreateClassicalWarmStart(const ClassicalWarmStartOptions& options,
                                                    std::string* error) {
  if (!options.IsValid(error)) return nullptr;
  std::unique_ptr<WarmStart> warm_start;
  switch (options.type) {
    case WarmStartType::kZero: warm_start = std::make_unique<ZeroWarmStart>(); break;
    case WarmStartType::kPrevious:
      warm_start = std::make_unique<PreviousSolutionWarmStart>();
      break;
    case WarmStartType::kExtrapolation:
      warm_start = std::make_unique<ExtrapolationWarmStart>(options.extrapolation_order);
      break;
    case WarmStartType::kProjection:
      warm_start = std::make_unique<ProjectionWarmStart>(options.projection_num_vectors);
      break;
  }
  warm_start->set_safeguard_options(options.safeguard);
  return warm_start;
}

}  // namespace warmstart
