# The bridge: turns a gnn::GraphNetwork and an adapter's GraphEncoding into a warmstart::WarmStart.
# The only library that sees both warmstart and gnn.
add_library(bridge src/learned_warm_start.cc)
target_include_directories(bridge PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bridge PUBLIC warmstart gnn PRIVATE warmstart_flags)
