# A PETSc program that uses the installed plugin the way a user would: find_package(warmstart
# COMPONENTS petsc) -> warmstart::warmstart_petsc, which brings PETSc (pkg-config) and MPI, the
# include folders, C++20 and the libraries' code-generation flags. No build type, no flags of the
# project, and C++ only, as many users' projects are (the package then finds MPI through its C++
# component). Built and run by the InstalledTreeBuildsAPetscConsumer test (tests/build/).
cmake_minimum_required(VERSION 3.25)
project(warmstart_petsc_consumer LANGUAGES CXX)

find_package(warmstart 0.1 REQUIRED COMPONENTS petsc)

add_executable(petsc_consumer petsc_consumer.cc)
target_link_libraries(petsc_consumer PRIVATE warmstart::warmstart_petsc)
