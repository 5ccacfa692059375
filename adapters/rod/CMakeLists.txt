# rod: the XPBD Cosserat rod simulator (model, state, kernels, projection system, step, scenes).
add_library(rod
  src/block_tridiagonal_solver.cc
  src/projection_system.cc
  src/projection_strategies.cc
  src/rod_dataset.cc
  src/rod_graph.cc
  src/rod_kernels.cc
  src/rod_learned_warm_start.cc
  src/rod_model.cc
  src/rod_simulator.cc
  src/rod_state.cc
  src/scene.cc
)
target_include_directories(rod PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rod PUBLIC warmstart bridge Eigen3::Eigen nlohmann_json::nlohmann_json
                      PRIVATE warmstart_flags)
include(${CMAKE_CURRENT_SOURCE_DIR}/contacts.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/ceres.cmake OPTIONAL)
