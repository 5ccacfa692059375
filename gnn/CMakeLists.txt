# The graph network library: graphs, MLPs, message passing, hand-written backpropagation, Adam
# training and the JSON model format. It knows graphs, not physics or solvers (docs/gnn.md).
add_library(gnn
  src/activation.cc
  src/graph.cc
  src/graph_hierarchy.cc
  src/graph_network_config.cc
  src/network_parameters.cc
  src/normalizer.cc
  src/graph_network.cc
  src/loss.cc
  src/backpropagation.cc
  src/adam.cc
  src/trainer.cc
  src/model_file.cc)
target_include_directories(gnn PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                      $<INSTALL_INTERFACE:include>)
# Eigen and nlohmann-json appear in public headers (matrices in the API, metadata as json).
target_link_libraries(gnn PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json warmstart_codegen
                      PRIVATE Threads::Threads $<BUILD_INTERFACE:warmstart_flags>)
warmstart_install_library(gnn HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/include)
