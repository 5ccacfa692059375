# Configures and builds tests/consumer/petsc against the installed tree in <PREFIX>, in a fresh
# <BINARY_DIR>, with no build type and no flags of the project, then runs it under
# `<MPIEXEC> -n <RANKS>` with -ksp_guess_type warmstart and checks what it printed.
# With -DHIDE_PETSC=ON it hides PETSc from pkg-config instead (PKG_CONFIG_LIBDIR set to an empty
# folder, as on a machine without petsc-dev) and checks that configuring fails with the package's
# reason, not with an error about a missing target.
# Usage: cmake -DPREFIX=<dir> -DSOURCE_DIR=<tests/consumer/petsc> -DBINARY_DIR=<dir>
#              -DCXX_COMPILER=<c++> -DGENERATOR=<name> -DMPIEXEC=<launcher>
#              -DRANKS=<n> [-DHIDE_PETSC=ON] -P petsc_consumer_test.cmake
include("${CMAKE_CURRENT_LIST_DIR}/run_step.cmake")

file(REMOVE_RECURSE "${BINARY_DIR}")
if(HIDE_PETSC)
  file(MAKE_DIRECTORY "${BINARY_DIR}-no-pkgconfig")
  execute_process(COMMAND "${CMAKE_COMMAND}" -E env --unset=PKG_CONFIG_PATH
                          "PKG_CONFIG_LIBDIR=${BINARY_DIR}-no-pkgconfig"
                          "${CMAKE_COMMAND}" -S "${SOURCE_DIR}" -B "${BINARY_DIR}" -G "${GENERATOR}"
                          -DCMAKE_PREFIX_PATH=${PREFIX} -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
                  RESULT_VARIABLE result OUTPUT_VARIABLE output ERROR_VARIABLE output)
  if(result EQUAL 0)
    message(FATAL_ERROR "the PETSc consumer configured with PETSc hidden:\n${output}")
  endif()
  string(REGEX REPLACE "[ \n]+" " " flat "${output}")
  if(NOT flat MATCHES "warmstart::warmstart_petsc needs PETSc and MPI: PETSc not found")
    message(FATAL_ERROR "configuring without PETSc did not give the package's reason:\n${output}")
  endif()
  message(STATUS "configuring without PETSc failed with the package's reason:\n${output}")
  return()
endif()
run("configuring the PETSc consumer" "${CMAKE_COMMAND}" -S "${SOURCE_DIR}" -B "${BINARY_DIR}"
    -G "${GENERATOR}" -DCMAKE_PREFIX_PATH=${PREFIX} -DCMAKE_CXX_COMPILER=${CXX_COMPILER})
run("building the PETSc consumer" "${CMAKE_COMMAND}" --build "${BINARY_DIR}")
run("running the PETSc consumer" "${MPIEXEC}" -n ${RANKS} "${BINARY_DIR}/petsc_consumer"
    -ksp_guess_type warmstart -ksp_guess_warmstart_type projection)
message(STATUS "${output}")
string(CONCAT solve_line "warmstart_petsc: ${RANKS} rank\\(s\\), "
              "KSPGuess warmstart \\(projection\\), 3 solves of [0-9]+ rows: "
              "[0-9]+, [0-9]+, [0-9]+ iterations, 3 predictions")
if(NOT output MATCHES "${solve_line}")
  message(FATAL_ERROR "the PETSc consumer's line is missing or different:\n${output}")
endif()
if(output MATCHES "FAILED")
  message(FATAL_ERROR "the PETSc consumer failed a check:\n${output}")
endif()
