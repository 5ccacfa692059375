add_executable(solver_bench solver_bench.cc)
target_link_libraries(solver_bench PRIVATE warmstart warmstart_testing benchmark::benchmark
                      warmstart_flags)
# Not a Google Benchmark: one run of whole sequences, printed as a table (docs/warmstart.md).
add_executable(recycled_bench recycled_bench.cc)
target_link_libraries(recycled_bench PRIVATE warmstart warmstart_testing warmstart_flags)
