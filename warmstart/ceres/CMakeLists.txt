# warmstart_ceres: nonlinear least squares over Ceres. The only target that sees Ceres headers
# (they are slow to compile and large), so the rest of the library builds without them.
find_package(Ceres REQUIRED)
# The shared libceres.so, not the static library Debian's config imports (cmake/WarmstartCeres.cmake
# says why).
include(WarmstartCeres)
add_library(warmstart_ceres src/nonlinear_least_squares.cc)
target_include_directories(warmstart_ceres PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(warmstart_ceres PUBLIC warmstart warmstart::ceres_library
                      PRIVATE $<BUILD_INTERFACE:warmstart_flags>)
warmstart_install_library(warmstart_ceres HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/include)
