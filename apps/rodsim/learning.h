// rodsim generate / rodsim train: the data and training commands of the rod's learned warm start.
#pragma once

namespace rodsim {

extern const char* const kGenerateUsage;
extern const char* const kTrainUsage;
/// `rodsim generate ...`; returns the exit status, throws UsageError on bad input.
int Generate(int argc, char** argv);
/// `rodsim train ...`; returns the exit status, throws UsageError on bad input.
int Train(int argc, char** argv);

}  // namespace rodsim
