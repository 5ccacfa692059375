# The PETSc plugin's tests, run by ctest under mpiexec with one and with two ranks (the second
# checks the distributed case and that it counts the iterations of the serial one). Only when the
# plugin is built (cmake/WarmstartPetsc.cmake says why not otherwise).
if(NOT TARGET warmstart_petsc)
  return()
endif()
add_executable(warm_start_guess_test warm_start_guess_test.cc petsc_test_main.cc)
target_link_libraries(warm_start_guess_test PRIVATE warmstart_petsc warmstart_testing GTest::gtest
                      warmstart_flags)
foreach(ranks 1 2)
  if(ranks EQUAL 1)
    set(name WarmStartGuessTest.OneRank)
  else()
    set(name WarmStartGuessTest.TwoRanks)
  endif()
  add_test(NAME ${name} COMMAND ${WARMSTART_MPIEXEC} -n ${ranks} $<TARGET_FILE:warm_start_guess_test>)
  # Both ranks busy-wait in MPI: the test takes the machine's two cores.
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${WARMSTART_MPI_TEST_ENVIRONMENT}"
                       PROCESSORS ${ranks} TIMEOUT 300)
endforeach()

# The plugin as a PETSc dynamic library: a program linking only PETSc gets the type through
# -dll_append (two ranks, projection guess: the warm solves must save iterations), and without it
# -ksp_guess_type warmstart is an unknown type (the test passes only if the program fails).
add_executable(dynamic_plugin_host dynamic_plugin_host.cc)
target_link_libraries(dynamic_plugin_host PRIVATE warmstart::petsc_library warmstart_flags)
add_dependencies(dynamic_plugin_host warmstart_petsc_dynamic)
add_test(NAME DynamicPluginIsLoadedWithDllAppend
         COMMAND ${WARMSTART_MPIEXEC} -n 2 $<TARGET_FILE:dynamic_plugin_host>
                 -dll_append $<TARGET_FILE:warmstart_petsc_dynamic> -ksp_guess_type warmstart
                 -ksp_guess_warmstart_type projection -expect_savings)
add_test(NAME WithoutDllAppendTheTypeIsUnknown
         COMMAND ${WARMSTART_MPIEXEC} -n 1 $<TARGET_FILE:dynamic_plugin_host>
                 -ksp_guess_type warmstart)
set_tests_properties(DynamicPluginIsLoadedWithDllAppend PROPERTIES
                     ENVIRONMENT "${WARMSTART_MPI_TEST_ENVIRONMENT}" PROCESSORS 2 TIMEOUT 60
                     PASS_REGULAR_EXPRESSION "guess warmstart, [0-9]+, [0-9]+, [0-9]+ iterations\n")
set_tests_properties(WithoutDllAppendTheTypeIsUnknown PROPERTIES
                     ENVIRONMENT "${WARMSTART_MPI_TEST_ENVIRONMENT}" TIMEOUT 60
                     PASS_REGULAR_EXPRESSION "Unable to find requested KSPGuess type warmstart")
