// Zero, previous-solution, extrapolation and projection (Fischer) warm starts.
#include "warmstart/classical_warm_starts.h"

#include "warmstart/enum_names.h"

#include <algorithm>
#include <cmath>

namespace warmstart {
namespace {

// A stored solution whose A-norm shrinks below this fraction of its original A-norm during
// Gram-Schmidt is numerically in the span of the newer ones and is dropped: keeping it would
// divide by a norm that is mostly rounding error.
constexpr double kDependenceThreshold = 1e-10;

void PushHistory(const Vector& solution, int capacity, std::deque<Vector>* history) {
  if (!history->empty() && history->front().size() != solution.size()) history->clear();
  if (static_cast<int>(history->size()) == capacity) {
    // Reuse the oldest vector's storage for the newest solution.
    Vector recycled = std::move(history->back());
    history->pop_back();
    recycled = solution;
    history->push_front(std::move(recycled));
  } else {
    history->push_front(solution);
  }
}

}  // namespace

void ZeroWarmStart::DoPredictGuess(const LinearOperator&, const Vector&, Vector* guess) {
  guess->setZero();
}

void PreviousSolutionWarmStart::DoPredictGuess(const LinearOperator& op, const Vector&,
                                               Vector* guess) {
  if (previous_.size() == op.rows()) *guess = previous_;
}

void PreviousSolutionWarmStart::DoObserveSolution(const LinearOperator&, const Vector&,
                                                  const Vector& solution) {
  previous_ = solution;
}

void PreviousSolutionWarmStart::DoReset() { previous_.resize(0); }

ExtrapolationWarmStart::ExtrapolationWarmStart(int order) : order_(std::clamp(order, 1, 2)) {}

std::string ExtrapolationWarmStart::Name() const {
  return "extrapolation(" + std::to_string(order_) + ")";
}

void ExtrapolationWarmStart::DoPredictGuess(const LinearOperator& op, const Vector&,
                                            Vector* guess) {
  if (history_.empty() || history_.front().size() != op.rows()) return;
  const int order = std::min(order_, static_cast<int>(history_.size()) - 1);
  if (order == 0) {
    *guess = history_[0];
  } else if (order == 1) {
    *guess = 2.0 * history_[0] - history_[1];
  } else {
    *guess = 3.0 * history_[0] - 3.0 * history_[1] + history_[2];
  }
}

void ExtrapolationWarmStart::DoObserveSolution(const LinearOperator&, const Vector&,
                                               const Vector& solution) {
  PushHistory(solution, order_ + 1, &history_);
}

void ExtrapolationWarmStart::DoReset() { history_.clear(); }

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
    if (!(energy > kDependenceThreshold * original_energy)) continue;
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
  if (history_.empty() || history_.front().size() != op.rows()) return;
  directions_.clear();
  for (const Vector& stored : history_) directions_.push_back(&stored);
  last_basis_size_ = ProjectOntoSpan(op, rhs, directions_, &basis_, &applied_basis_, guess);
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

void ProjectionWarmStart::DoObserveSolution(const LinearOperator&, const Vector&,
                                            const Vector& solution) {
  PushHistory(solution, max_num_vectors_, &history_);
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

bool ParseWarmStartType(const std::string& name, WarmStartType* type) {
  return ParseEnumName(name,
                       {WarmStartType::kZero, WarmStartType::kPrevious, WarmStartType::kExtrapolation,
                        WarmStartType::kProjection},
                       WarmStartTypeToString, type);
}

bool ClassicalWarmStartOptions::IsValid(std::string* error) const {
  if (extrapolation_order < 1 || extrapolation_order > 2) {
    if (error != nullptr) {
      *error = "extrapolation_order = " + std::to_string(extrapolation_order) + " must be 1 or 2";
    }
    return false;
  }
  if (projection_num_vectors < 1 || projection_num_vectors > 64) {
    if (error != nullptr) {
      *error = "projection_num_vectors = " + std::to_string(projection_num_vectors) +
               " must be in [1, 64]";
    }
    return false;
  }
  return true;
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
