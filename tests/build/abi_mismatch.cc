// Compiled by the AbiGuardRejectsMismatchedFlags test against the installed headers with other
// instruction-set flags than the libraries: it must fail to compile with the guard's message
// (warmstart/types.h), not link and crash.
#include "warmstart/conjugate_gradient.h"

int main() {
  warmstart::Vector x = warmstart::Vector::Zero(3);
  return static_cast<int>(x.size()) - 3;
}
