# Google Benchmark of the rod simulator's stages against N (docs/rod_simulator.md).
if(NOT TARGET rod_solve)
  message(STATUS "Skipping this benchmark: it needs rod_solve, which is not built")
  return()
endif()
add_executable(rod_benchmark rod_benchmark.cc)
target_link_libraries(rod_benchmark PRIVATE rod_solve benchmark::benchmark warmstart_flags)
# Rod assemblies against size (docs/assemblies.md): a plain program printing Markdown tables.
if(TARGET rod)
  add_executable(assembly_bench assembly_bench.cc)
  target_link_libraries(assembly_bench PRIVATE rod warmstart_flags)
endif()
