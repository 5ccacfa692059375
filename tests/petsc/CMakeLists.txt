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
