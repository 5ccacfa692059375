// `rodsim sweep`: the measurement tables of docs/rod_simulator.md (cost against N for every
// solver and warm start; accuracy against time for every inner tolerance and stopping policy).
#pragma once

namespace rodsim {

extern const char* const kSweepUsage;

/// Runs the sweep with the command line of `rodsim sweep ...`; prints Markdown tables.
int Sweep(int argc, char** argv);

}  // namespace rodsim
