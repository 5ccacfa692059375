// Preconditioners for conjugate gradient: none, Jacobi, block-Jacobi and incomplete Cholesky.
// Each is set up from a LinearOperator (Compute) before a solve and applied as z = M^-1 r.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "warmstart/linear_operator.h"
#include "warmstart/types.h"

namespace warmstart {

enum class PreconditionerType { kNone, kJacobi, kBlockJacobi, kIncompleteCholesky };

const char* PreconditionerTypeToString(PreconditionerType type);
/// Parses "none", "jacobi", "block_jacobi", "incomplete_cholesky"; false if unknown.
bool ParsePreconditionerType(const std::string& name, PreconditionerType* type);
/// The types in documentation order.
const std::vector<PreconditionerType>& AllPreconditionerTypes();

class Preconditioner {
 public:
  virtual ~Preconditioner() = default;
  /// Sets up M from the operator. Returns false with a message if the operator does not expose
  /// what this preconditioner needs or M is not positive definite.
  virtual bool Compute(const LinearOperator& op, std::string* error) = 0;
  /// z = M^-1 r. Must not allocate; `z` must not alias `r`.
  virtual void Apply(const Vector& r, Vector* z) const = 0;
  /// y = M x, the preconditioner itself (not its inverse), after Compute; `y` must not alias
  /// `x`. Used by the recycled space's Rayleigh-Ritz step (once per solve, may allocate).
  virtual void Multiply(const Vector& x, Vector* y) const = 0;
};

/// Creates the preconditioner of the given type (block_size is used by kBlockJacobi only).
std::unique_ptr<Preconditioner> CreatePreconditioner(PreconditionerType type, int block_size);

}  // namespace warmstart
