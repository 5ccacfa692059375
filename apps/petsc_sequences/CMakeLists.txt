# Sequences of systems solved with PETSc's KSP under each initial guess, PETSc's own (fischer,
# pod) and this library's (-ksp_guess_type warmstart): docs/petsc.md. Only with the PETSc plugin.
# The rod sequence needs the rod simulator (its scene stage).
if(NOT TARGET warmstart_petsc)
  return()
endif()
if(NOT TARGET rod)
  message(STATUS "Skipping petsc_sequences: it needs rod, which is not built")
  return()
endif()
add_executable(petsc_sequences petsc_sequences.cc)
target_link_libraries(petsc_sequences PRIVATE warmstart_petsc rod rod_petsc warmstart_flags)
if(WARMSTART_BUILD_TESTS)
  # Every guess, PETSc's and the library's, on a small heat sequence over two ranks: each solve
  # must meet the stopping rule (the program exits with 2 otherwise). About a second.
  add_test(NAME PetscSequencesHeatMeetsTheStoppingRuleOnTwoRanks
           COMMAND ${WARMSTART_MPIEXEC} -n 2 $<TARGET_FILE:petsc_sequences> -grid 24 -steps 8)
  set_tests_properties(PetscSequencesHeatMeetsTheStoppingRuleOnTwoRanks PROPERTIES
    ENVIRONMENT "${WARMSTART_MPI_TEST_ENVIRONMENT}" PROCESSORS 2 TIMEOUT 120)
  # The rod network per rank on two steps of the net's systems: the learned guess must not fail
  # on any solve (exit status 1 with its error otherwise) and each solve must meet the stopping
  # rule. About 5 s.
  add_test(NAME PetscSequencesRodLearnedMeetsTheStoppingRuleOnTwoRanks
           COMMAND ${WARMSTART_MPIEXEC} -n 2 $<TARGET_FILE:petsc_sequences> -problem rod -steps 2
                   -scene ${PROJECT_SOURCE_DIR}/scenes/net.json
                   -model ${PROJECT_SOURCE_DIR}/models/net.json -guesses zero,learned)
  set_tests_properties(PetscSequencesRodLearnedMeetsTheStoppingRuleOnTwoRanks PROPERTIES
    ENVIRONMENT "${WARMSTART_MPI_TEST_ENVIRONMENT}" PROCESSORS 2 TIMEOUT 120)
endif()
