# WARMSTART_SKIP_DIRS=gnn (and WARMSTART_WITH_PETSC=OFF) must give a project that configures,
# builds and installs what remains:
# the configure output names every target left out, gnn is not built, and the installed package
# exports the targets below gnn and none above it.
# Usage: cmake -DSOURCE_DIR=<repo> -DBINARY_DIR=<dir> -DGENERATOR=<name> -DCXX_COMPILER=<c++>
#              -DJOBS=<n> -P skip_dirs_test.cmake
include("${CMAKE_CURRENT_LIST_DIR}/run_step.cmake")

file(REMOVE_RECURSE "${BINARY_DIR}")
run("configuring with WARMSTART_SKIP_DIRS=gnn" "${CMAKE_COMMAND}" -S "${SOURCE_DIR}"
    -B "${BINARY_DIR}" -G "${GENERATOR}" -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
    -DCMAKE_BUILD_TYPE=Release -DWARMSTART_SKIP_DIRS=gnn -DWARMSTART_BUILD_TESTS=OFF
    -DWARMSTART_BUILD_BENCHMARKS=OFF -DWARMSTART_WITH_PETSC=OFF)
# Without PETSc (as on a machine without petsc-dev) the plugin is left out with the reason and
# everything else still builds and installs.
if(NOT output MATCHES "warmstart_petsc: not built \\(WARMSTART_WITH_PETSC=OFF\\)")
  message(FATAL_ERROR "the configure output does not say that warmstart_petsc is left out:\n${output}")
endif()
foreach(skipped rod_learning rod_data rod rodsim)
  if(NOT output MATCHES "Skipping ${skipped}: it needs ")
    message(FATAL_ERROR "the configure output does not report ${skipped} as skipped:\n${output}")
  endif()
endforeach()
run("building with WARMSTART_SKIP_DIRS=gnn" "${CMAKE_COMMAND}" --build "${BINARY_DIR}" -j ${JOBS})
run("installing with WARMSTART_SKIP_DIRS=gnn" "${CMAKE_COMMAND}" --install "${BINARY_DIR}"
    --prefix "${BINARY_DIR}/installed")
file(GLOB_RECURSE targets_file "${BINARY_DIR}/installed/*/warmstartTargets.cmake")
file(READ "${targets_file}" targets)
foreach(target warmstart warmstart_ceres rod_model rod_solve rod_contacts rod_ceres)
  if(NOT targets MATCHES "add_library\\(warmstart::${target} ")
    message(FATAL_ERROR "the installed package does not export warmstart::${target}")
  endif()
endforeach()
foreach(target gnn bridge rod_learning rod_data rod)
  if(targets MATCHES "add_library\\(warmstart::${target} ")
    message(FATAL_ERROR "warmstart::${target} was exported although gnn was skipped")
  endif()
endforeach()
message(STATUS "WARMSTART_SKIP_DIRS=gnn configures, builds and installs")
