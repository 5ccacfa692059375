// The stopping rule shared by every solver.
#include "warmstart/linear_solver.h"

#include <algorithm>
#include <cmath>

#include "internal/solve_checks.h"

namespace warmstart {

bool StoppingCriteria::IsValid(std::string* error) const {
  return internal::CheckStopping(max_num_iterations, relative_tolerance, absolute_tolerance,
                                 error);
}

double StoppingCriteria::Threshold(double rhs_norm) const {
  return std::max(relative_tolerance * rhs_norm, absolute_tolerance);
}

}  // namespace warmstart
