# Google Benchmark of the rod simulator's stages against N (docs/rod_simulator.md).
add_executable(rod_benchmark rod_benchmark.cc)
target_link_libraries(rod_benchmark PRIVATE rod benchmark::benchmark warmstart_flags)
