# Google Benchmark of graph network inference (docs/gnn.md has the table and the command).
if(NOT TARGET gnn)
  message(STATUS "Skipping this benchmark: it needs gnn, which is not built")
  return()
endif()
add_executable(gnn_inference_bench gnn_inference_bench.cc)
target_link_libraries(gnn_inference_bench PRIVATE gnn benchmark::benchmark warmstart_flags)
