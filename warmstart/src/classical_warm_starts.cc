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

void ProjectionWarmStart::DoPredictGuess(const LinearOperator& op, const Vector& rhs,
                                         Vector* guess) {
  last_basis_size_ = 0;
  const int n = op.rows();
  if (history_.empty() || history_.front().size() != n) return;
  const int k = static_cast<int>(history_.size());
  basis_.resize(n, k);
  applied_basis_.resize(n, k);
  int m = 0;
  for (const Vector& stored : history_) {
    auto u = basis_.col(m);
    auto au = applied_basis_.col(m);
    u = stored;
    op.Apply(u, au);
    const double original_energy = u.dot(au);
    if (!(original_energy > 0.0) || !std::isfinite(original_energy)) continue;
    // Modified Gram-Schmidt in the A inner product, twice ("twice is enough", Kahan/Parlett).
    for (int pass = 0; pass < 2; ++pass) {
      for (int j = 0; j < m; ++j) {
        const double c = basis_.col(j).dot(au);
        u.noalias() -= c * basis_.col(j);
        au.noalias() -= c * applied_basis_.col(j);
      }
    }
    const double energy = u.dot(au);
    if (!(energy > kDependenceThreshold * original_energy)) continue;
    const double inverse_norm = 1.0 / std::sqrt(energy);
    u *= inverse_norm;
    au *= inverse_norm;
    ++m;
  }
  last_basis_size_ = m;
  // x0 = sum_j u_j (u_j' A x*) = sum_j u_j (u_j' b): the A-orthogonal projection of x*.
  for (int j = 0; j < m; ++j) guess->noalias() += basis_.col(j).dot(rhs) * basis_.col(j);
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
