# The PETSc plugin: the library's warm starts as a KSPGuess type (docs/petsc.md). A box above
# warmstart; nothing below includes it. Built only when cmake/WarmstartPetsc.cmake found PETSc and
# MPI (WARMSTART_HAVE_PETSC).
add_library(warmstart_petsc
  src/warm_start_guess.cc
  src/eigen_conversion.cc
  src/stopping_rule.cc
  src/internal/distributed_span.cc)
target_include_directories(warmstart_petsc PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(warmstart_petsc PUBLIC warmstart warmstart::petsc_library
                      PRIVATE warmstart_flags)
