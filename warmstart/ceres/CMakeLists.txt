# warmstart_ceres: nonlinear least squares over Ceres. The only target that sees Ceres headers
# (they are slow to compile and large), so the rest of the library builds without them.
find_package(Ceres REQUIRED)
add_library(warmstart_ceres src/nonlinear_least_squares.cc)
target_include_directories(warmstart_ceres PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(warmstart_ceres PUBLIC warmstart Ceres::ceres PRIVATE warmstart_flags)
