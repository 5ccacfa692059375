// rodsim's optional MPI (see mpi_shards.h). Compiled with RODSIM_HAVE_MPI=0 it has no MPI.
#include "mpi_shards.h"

#include <algorithm>
#include <cstdlib>

#if RODSIM_HAVE_MPI
// The C interface only: OpenMPI's and MPICH's deprecated C++ bindings need a library rodsim does
// not link.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace rodsim {
namespace {

MpiWorld world;

#if RODSIM_HAVE_MPI
bool started = false;

bool LaunchedByMpi() {
  for (const char* variable : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK"}) {
    if (std::getenv(variable) != nullptr) return true;
  }
  return false;
}
// Messages travel in pieces below MPI's int count limit.
constexpr long long kChunkBytes = 1ll << 30;
#endif

}  // namespace

const MpiWorld& StartMpiIfLaunched(int* argc, char*** argv) {
#if RODSIM_HAVE_MPI
  if (!started && LaunchedByMpi()) {
    MPI_Init(argc, argv);
    MPI_Comm_rank(MPI_COMM_WORLD, &world.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &world.size);
    started = true;
  }
#else
  (void)argc;
  (void)argv;
#endif
  return world;
}

const MpiWorld& World() { return world; }

void StopMpi() {
#if RODSIM_HAVE_MPI
  if (started) MPI_Finalize();
  started = false;
#endif
}

bool AllRanksOk(bool ok) {
#if RODSIM_HAVE_MPI
  if (started && world.size > 1) {
    int local = ok ? 1 : 0, all = 0;
    MPI_Allreduce(&local, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    return all == 1;
  }
#endif
  return ok;
}

std::vector<std::string> GatherOnRankZero(const std::string& bytes) {
  std::vector<std::string> gathered;
#if RODSIM_HAVE_MPI
  if (started && world.size > 1) {
    long long size = static_cast<long long>(bytes.size());
    std::vector<long long> sizes(world.size);
    MPI_Gather(&size, 1, MPI_LONG_LONG, sizes.data(), 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
    if (world.rank != 0) {
      for (long long offset = 0; offset < size; offset += kChunkBytes) {
        const int piece = static_cast<int>(std::min(kChunkBytes, size - offset));
        MPI_Send(bytes.data() + offset, piece, MPI_BYTE, 0, 0, MPI_COMM_WORLD);
      }
      return gathered;
    }
    gathered.resize(world.size);
    gathered[0] = bytes;
    for (int rank = 1; rank < world.size; ++rank) {
      gathered[rank].resize(static_cast<size_t>(sizes[rank]));
      for (long long offset = 0; offset < sizes[rank]; offset += kChunkBytes) {
        const int piece = static_cast<int>(std::min(kChunkBytes, sizes[rank] - offset));
        MPI_Recv(gathered[rank].data() + offset, piece, MPI_BYTE, rank, 0, MPI_COMM_WORLD,
                 MPI_STATUS_IGNORE);
      }
    }
    return gathered;
  }
#endif
  gathered.push_back(bytes);
  return gathered;
}

}  // namespace rodsim
