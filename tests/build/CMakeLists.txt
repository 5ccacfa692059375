# Tests of the build itself (they run cmake, not GoogleTest): the build tree installs, a project
# of its own builds against the installed tree with find_package(warmstart) and runs
# (tests/consumer/), the ABI guard rejects code compiled with other instruction-set flags, and
# WARMSTART_SKIP_DIRS leaves a project that builds. None rebuilds this build tree; they need it
# built, as every ctest does.
set(prefix ${CMAKE_CURRENT_BINARY_DIR}/installed)
if(TARGET warmstart_petsc)
  set(with_petsc ON)
else()
  set(with_petsc OFF)
endif()
add_test(NAME BuildTreeInstallsIntoAPrefix
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DPREFIX=${prefix}
                 -DWITH_PETSC=${with_petsc} -P ${CMAKE_CURRENT_SOURCE_DIR}/install_tree.cmake)
set_tests_properties(BuildTreeInstallsIntoAPrefix PROPERTIES FIXTURES_SETUP installed_tree)

if(TARGET rod)
  add_test(NAME InstalledTreeBuildsAConsumer
           COMMAND ${CMAKE_COMMAND} -DPREFIX=${prefix}
                   -DSOURCE_DIR=${PROJECT_SOURCE_DIR}/tests/consumer
                   -DBINARY_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer
                   "-DGENERATOR=${CMAKE_GENERATOR}"
                   -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
                   -DSCENE=${PROJECT_SOURCE_DIR}/scenes/bending_rod.json
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer_test.cmake)
  set_tests_properties(InstalledTreeBuildsAConsumer PROPERTIES FIXTURES_REQUIRED installed_tree)
endif()

# The PETSc plugin from the installed tree (find_package(warmstart COMPONENTS petsc)): a consumer
# that selects the guess type with -ksp_guess_type warmstart and solves on two ranks. Only when
# the plugin is built; without PETSc the package says so instead (warmstartConfig.cmake).
if(TARGET warmstart_petsc)
  add_test(NAME InstalledTreeBuildsAPetscConsumer
           COMMAND ${CMAKE_COMMAND} -DPREFIX=${prefix}
                   -DSOURCE_DIR=${PROJECT_SOURCE_DIR}/tests/consumer/petsc
                   -DBINARY_DIR=${CMAKE_CURRENT_BINARY_DIR}/petsc_consumer
                   "-DGENERATOR=${CMAKE_GENERATOR}"
                   -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
                   -DMPIEXEC=${WARMSTART_MPIEXEC} -DRANKS=2
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/petsc_consumer_test.cmake)
  # Two ranks busy-wait in MPI while they run; OpenMPI needs the test environment as root.
  set_tests_properties(InstalledTreeBuildsAPetscConsumer PROPERTIES
    FIXTURES_REQUIRED installed_tree ENVIRONMENT "${WARMSTART_MPI_TEST_ENVIRONMENT}" PROCESSORS 2)
  # The same package on a machine whose pkg-config has no PETSc: the component is not found and
  # find_package says why.
  add_test(NAME InstalledTreeSaysWhyThePetscComponentIsMissing
           COMMAND ${CMAKE_COMMAND} -DPREFIX=${prefix}
                   -DSOURCE_DIR=${PROJECT_SOURCE_DIR}/tests/consumer/petsc
                   -DBINARY_DIR=${CMAKE_CURRENT_BINARY_DIR}/petsc_consumer_hidden
                   "-DGENERATOR=${CMAKE_GENERATOR}" -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
                   -DHIDE_PETSC=ON -P ${CMAKE_CURRENT_SOURCE_DIR}/petsc_consumer_test.cmake)
  set_tests_properties(InstalledTreeSaysWhyThePetscComponentIsMissing PROPERTIES
                       FIXTURES_REQUIRED installed_tree)
endif()

# A translation unit compiled against the installed headers with other instruction-set flags than
# the libraries': none when they were built for AVX or AVX-512 (the compiler's x86-64 baseline
# aligns to 16 bytes), -mavx when they were built for the baseline. -std=c++20 is the language the
# headers need; only the instruction sets differ. Only compiled, never run.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  if(WARMSTART_EIGEN_MAX_ALIGN_BYTES GREATER 16)
    set(other_flags "")
    set(other_align 16)
  else()
    set(other_flags -mavx)
    set(other_align 32)
  endif()
  get_target_property(eigen_include_dirs Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  list(TRANSFORM eigen_include_dirs PREPEND -I)
  add_test(NAME AbiGuardRejectsMismatchedFlags
           COMMAND ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only ${other_flags} -I${prefix}/include
                   ${eigen_include_dirs} ${CMAKE_CURRENT_SOURCE_DIR}/abi_mismatch.cc)
  string(CONCAT guard_message
         "warmstart ABI mismatch: this translation unit is compiled with "
         "EIGEN_MAX_ALIGN_BYTES=${other_align}, the warmstart libraries were built with "
         "EIGEN_MAX_ALIGN_BYTES=${WARMSTART_EIGEN_MAX_ALIGN_BYTES} .*"
         "Link the CMake target warmstart::warmstart")
  set_tests_properties(AbiGuardRejectsMismatchedFlags PROPERTIES
    FIXTURES_REQUIRED installed_tree PASS_REGULAR_EXPRESSION "${guard_message}")
endif()

# Configures and builds the whole project again without gnn, in its own folder: 3.8 to 4.6 minutes
# on a 2-core machine under load, hence the label "slow" (ctest -LE slow leaves it out; CI runs it).
include(ProcessorCount)
ProcessorCount(jobs)
add_test(NAME SkipDirsLeavesAProjectThatBuilds
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DBINARY_DIR=${CMAKE_CURRENT_BINARY_DIR}/skip_gnn "-DGENERATOR=${CMAKE_GENERATOR}"
                 -DCXX_COMPILER=${CMAKE_CXX_COMPILER} -DJOBS=${jobs}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/skip_dirs_test.cmake)
set_tests_properties(SkipDirsLeavesAProjectThatBuilds PROPERTIES LABELS slow TIMEOUT 1200)
