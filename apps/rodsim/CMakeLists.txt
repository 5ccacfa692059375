# rodsim: simulate scenes, write summary/trajectory/plot/viewer page, print measurement tables.
if(NOT TARGET rod OR NOT TARGET rod_data)
  message(STATUS "Skipping rodsim: it needs the rod and rod_data targets, which are not built")
  return()
endif()
add_executable(rodsim main.cc assembly_samples.cc evaluate.cc learning.cc mpi_shards.cc svg_plot.cc sweep.cc view.cc)
target_link_libraries(rodsim PRIVATE rod rod_data nlohmann_json::nlohmann_json warmstart_flags)
# MPI is optional: with it, mpiexec -n K rodsim generate shards the trajectories over the ranks
# (apps/rodsim/mpi_shards.h); without it, or started without a launcher, rodsim is serial.
find_package(MPI QUIET COMPONENTS C)
if(MPI_C_FOUND)
  target_link_libraries(rodsim PRIVATE MPI::MPI_C)
  target_compile_definitions(rodsim PRIVATE RODSIM_HAVE_MPI=1)
else()
  target_compile_definitions(rodsim PRIVATE RODSIM_HAVE_MPI=0)
  message(STATUS "rodsim: built without MPI (no MPI for C found; install libopenmpi-dev and "
                 "openmpi-bin for mpiexec -n K rodsim generate)")
endif()
# The viewer page script (viewer/), when it could be built; else rodsim view says why not.
if(TARGET viewer_bundle)
  target_link_libraries(rodsim PRIVATE viewer_bundle)
  target_compile_definitions(rodsim PRIVATE WARMSTART_HAVE_VIEWER=1)
else()
  get_property(viewer_reason GLOBAL PROPERTY WARMSTART_VIEWER_MISSING_REASON)
  target_compile_definitions(rodsim PRIVATE WARMSTART_HAVE_VIEWER=0
                             "WARMSTART_VIEWER_MISSING_REASON=\"${viewer_reason}\"")
endif()
