# The generic warm-start library: operators, solvers (CG, Gauss-Seidel, CHOLMOD, block
# Cholesky), warm starts.
# Knows no physics and no neural network (checked by the LayeringIsOneDirectional test).
add_library(warmstart
  src/linear_operator.cc
  src/solve_summary.cc
  src/linear_solver.cc
  src/preconditioner.cc
  src/conjugate_gradient.cc
  src/deflated_conjugate_gradient.cc
  src/gauss_seidel.cc
  src/cholmod_solver.cc
  src/block_cholesky_solver.cc
  src/warm_start.cc
  src/classical_warm_starts.cc
  src/solve_with_warm_start.cc
  src/unknown_layout.cc
  src/inner_stopping.cc
  src/outer_loop.cc
  src/option_schema.cc
  src/eigen_style.cc
  src/internal/conjugate_gradient_kernel.cc
  src/internal/recycled_space.cc
  src/internal/solve_checks.cc)
# warmstart/config.h is generated (cmake/WarmstartAbi.cmake).
target_include_directories(warmstart PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                            $<BUILD_INTERFACE:${WARMSTART_GENERATED_INCLUDE_DIR}>
                                            $<INSTALL_INTERFACE:include>
                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Warning flags stay in the build tree ($<BUILD_INTERFACE>); the code-generation flags are exported.
target_link_libraries(warmstart PUBLIC Eigen3::Eigen warmstart_codegen
                      PRIVATE Cholmod::cholmod $<BUILD_INTERFACE:warmstart_flags>)
# test_problems.h belongs to warmstart_testing, which is not installed (WarmstartInstall.cmake).
warmstart_install_library(warmstart HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/include
                          EXCLUDE test_problems.h)

# Test-system generators shared by tests, benchmarks and examples (not needed by users' solves).
add_library(warmstart_testing src/test_problems.cc)
target_link_libraries(warmstart_testing PUBLIC warmstart PRIVATE warmstart_flags)
add_subdirectory(ceres)
