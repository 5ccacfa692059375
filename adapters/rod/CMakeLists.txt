# The rod adapter, one target per stage of the step (docs/architecture.md), in layer order:
#   rod_model     segments, joints, state, kernels, step options, the paper's scenarios
#   rod_solve     projection systems, the chain solver, projection strategies, the XPBD stepper
#   rod_contacts  detection, contact geometry and projection (above solve: a ContactHandler)
#   rod_learning  the rod graph encoding and the learned warm start (gnn, bridge)
#   rod_data      training data sets and the losses that need S
#   rod_ceres     the step as nonlinear least squares (the only rod target that sees Ceres)
#   rod           scene files, the stepper factory over all of them and the run loop
# A target whose dependencies were left out (WARMSTART_SKIP_DIRS) is skipped with a message.
function(rod_add_library name)
  cmake_parse_arguments(ARG "" "DIR" "SOURCES;PUBLIC;PRIVATE;REQUIRES" ${ARGN})
  foreach(required ${ARG_REQUIRES})
    if(NOT TARGET ${required})
      message(STATUS "Skipping ${name}: it needs ${required}, which is not built")
      return()
    endif()
  endforeach()
  add_library(${name} ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/${ARG_DIR}/include> $<INSTALL_INTERFACE:include>)
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC}
                        PRIVATE ${ARG_PRIVATE} $<BUILD_INTERFACE:warmstart_flags>)
  warmstart_install_library(${name} HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/${ARG_DIR}/include)
endfunction()

rod_add_library(rod_model DIR model
  SOURCES model/src/paper_scenarios.cc model/src/rod_kernels.cc model/src/rod_model.cc
          model/src/rod_state.cc model/src/step_options.cc model/src/stepper.cc
  PUBLIC warmstart Eigen3::Eigen)
rod_add_library(rod_solve DIR solve
  SOURCES solve/src/block_tridiagonal_solver.cc solve/src/projection_strategies.cc
          solve/src/projection_system.cc solve/src/rod_simulator.cc
          solve/src/tree_ldlt_solver.cc
  PUBLIC rod_model warmstart)
rod_add_library(rod_contacts DIR contacts
  SOURCES contacts/src/contact_geometry.cc contacts/src/rod_contacts.cc contacts/src/spatial_hash.cc
  PUBLIC rod_solve)
rod_add_library(rod_learning DIR learning REQUIRES bridge
  SOURCES learning/src/rod_graph.cc learning/src/rod_learned_warm_start.cc
  PUBLIC rod_solve bridge nlohmann_json::nlohmann_json)
rod_add_library(rod_data DIR data REQUIRES rod_learning
  SOURCES data/src/rod_dataset.cc
  PUBLIC rod_learning)
rod_add_library(rod_ceres DIR ceres REQUIRES warmstart_ceres
  SOURCES ceres/src/rod_ceres_step.cc
  PUBLIC rod_model warmstart_ceres)
rod_add_library(rod DIR scene REQUIRES rod_learning rod_ceres
  SOURCES scene/src/assembly_generators.cc scene/src/scene.cc scene/src/scene_run.cc scene/src/scene_stepper.cc
  PUBLIC rod_solve rod_contacts rod_learning rod_ceres nlohmann_json::nlohmann_json)
