# Finds PETSc (pkg-config module "petsc", Debian's petsc-dev) and the MPI for C it was built with,
# and defines warmstart::petsc_library (PkgConfig::PETSC and MPI::MPI_C, or MPI::MPI_CXX in a
# project without C), which warmstart_petsc links PUBLIC (its headers include petscksp.h). One
# definition for the build (cmake/WarmstartPetsc.cmake) and for the installed package
# (warmstartConfig.cmake, where it ships beside the config), so the plugin and its users find
# PETSc and MPI the same way, on the user's machine, with no path of the build tree.
# Sets WARMSTART_PETSC_LIBRARY_FOUND (TRUE/FALSE) and, when FALSE, WARMSTART_PETSC_LIBRARY_REASON.
set(WARMSTART_PETSC_LIBRARY_FOUND FALSE)
set(WARMSTART_PETSC_LIBRARY_REASON "")
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(PETSC QUIET IMPORTED_TARGET petsc)
endif()
if(NOT PETSC_FOUND)
  # CONCAT, not a list: the text holds a semicolon.
  string(CONCAT WARMSTART_PETSC_LIBRARY_REASON
         "PETSc not found (pkg-config module \"petsc\"; install Debian's petsc-dev, e.g. "
         "scripts/install_deps.sh --test)")
  return()
endif()
# PETSc's headers and library need MPI's C interface. FindMPI finds it through the C compiler when
# C is enabled (as in the build); a C++-only project (a typical user) gets the same library and
# headers through the C++ component, with MPI_CXX_SKIP_MPICXX (set in the caller's scope) so that
# mpi.h does not pull in the deprecated MPI-2 C++ bindings.
get_property(_warmstart_languages GLOBAL PROPERTY ENABLED_LANGUAGES)
if("C" IN_LIST _warmstart_languages)
  set(_warmstart_mpi_component C)
else()
  set(_warmstart_mpi_component CXX)
  set(MPI_CXX_SKIP_MPICXX TRUE)
endif()
unset(_warmstart_languages)
find_package(MPI QUIET COMPONENTS ${_warmstart_mpi_component})
if(NOT MPI_${_warmstart_mpi_component}_FOUND)
  string(CONCAT WARMSTART_PETSC_LIBRARY_REASON "PETSc ${PETSC_VERSION} found but no MPI for "
         "${_warmstart_mpi_component} (install openmpi-bin and libopenmpi-dev)")
  return()
endif()
if(NOT TARGET warmstart::petsc_library)
  add_library(warmstart::petsc_library INTERFACE IMPORTED)
  target_link_libraries(warmstart::petsc_library INTERFACE PkgConfig::PETSC
                        MPI::MPI_${_warmstart_mpi_component})
endif()
unset(_warmstart_mpi_component)
set(WARMSTART_PETSC_LIBRARY_FOUND TRUE)
