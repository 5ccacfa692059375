// rodsim over MPI (optional): when rodsim is built with MPI and started by a launcher
// (mpiexec -n K rodsim ...), the ranks share the embarrassingly parallel work, each its shard,
// and rank 0 gathers the results and writes exactly what a serial run writes. Without MPI, or
// started without a launcher, rodsim is the serial program (one "rank"), with no MPI call at all.
#pragma once

#include <string>
#include <vector>

namespace rodsim {

struct MpiWorld {
  int rank = 0;
  int size = 1;
};

/// Initialises MPI if rodsim was built with it and a launcher started it (OpenMPI, MPICH and
/// PMIx set their variables); idempotent. The world of this process (rank 0 of 1 otherwise).
const MpiWorld& StartMpiIfLaunched(int* argc, char*** argv);
const MpiWorld& World();
/// Finalises MPI if it was started (at the end of main, also after an error).
void StopMpi();
/// True if `ok` on every rank (a collective call when size > 1).
bool AllRanksOk(bool ok);
/// Each rank's `bytes`, in rank order, on rank 0; an empty list on the other ranks.
std::vector<std::string> GatherOnRankZero(const std::string& bytes);

}  // namespace rodsim
