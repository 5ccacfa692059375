# The bridge: turns a gnn::GraphNetwork and an adapter's GraphEncoding into a warmstart::WarmStart.
# The only library that sees both warmstart and gnn.
add_library(bridge src/learned_warm_start.cc)
target_include_directories(bridge PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                         $<INSTALL_INTERFACE:include>)
target_link_libraries(bridge PUBLIC warmstart gnn PRIVATE $<BUILD_INTERFACE:warmstart_flags>)
warmstart_install_library(bridge HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/include)
