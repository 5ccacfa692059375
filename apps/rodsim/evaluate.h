// rodsim evaluate: the paper's evaluation of the learned warm start beside the classical guesses
// (docs/learned_warm_start.md has the tables and the commands).
#pragma once

namespace rodsim {

extern const char* const kEvaluateUsage;
int Evaluate(int argc, char** argv);

}  // namespace rodsim
