# rod_ceres (issue 7): one rod time step as nonlinear least squares over Ceres. The only rod target
# that sees Ceres; included from adapters/rod/CMakeLists.txt when present.
add_library(rod_ceres src/rod_ceres_step.cc)
target_link_libraries(rod_ceres PUBLIC rod warmstart_ceres PRIVATE warmstart_flags)
