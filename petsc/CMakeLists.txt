# The PETSc plugin: the library's warm starts as a KSPGuess type (docs/petsc.md). A box above
# warmstart; nothing below includes it. Built only when cmake/WarmstartPetsc.cmake found PETSc and
# MPI (WARMSTART_HAVE_PETSC).
add_library(warmstart_petsc
  src/warm_start_guess.cc
  src/eigen_conversion.cc
  src/stopping_rule.cc
  src/galerkin_projection.cc
  src/internal/distributed_span.cc)
target_include_directories(warmstart_petsc PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                  $<INSTALL_INTERFACE:include>
                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# The warning flags stay in the build tree (the exported target must not name them).
target_link_libraries(warmstart_petsc PUBLIC warmstart warmstart::petsc_library
                      PRIVATE $<BUILD_INTERFACE:warmstart_flags>)
# Installed as the package's component "petsc" (export set warmstartPetscTargets,
# cmake/WarmstartInstall.cmake): find_package(warmstart COMPONENTS petsc) ->
# warmstart::warmstart_petsc. src/internal/ stays private; include/warmstart_petsc/ is installed.
warmstart_install_library(warmstart_petsc HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/include
                          EXPORT warmstartPetscTargets)

# The same type as a PETSc dynamic library (-dll_append, docs/petsc.md "As a dynamic plugin"):
# a module with the static plugin and library inside (all position-independent), resolving PETSc
# against the program's own libpetsc. Debian's PETSc is built with dynamic libraries
# (PETSC_HAVE_DYNAMIC_LIBRARIES). In the build tree's lib/; not installed yet.
add_library(warmstart_petsc_dynamic MODULE src/dynamic_library.cc)
target_link_libraries(warmstart_petsc_dynamic PRIVATE warmstart_petsc warmstart_flags)
set_target_properties(warmstart_petsc_dynamic PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
