# warmstart: predicted initial guesses for iterative solvers, and an XPBD rod simulator that uses
# a graph network to predict its constraint projection. One target per box of docs/architecture.md.
cmake_minimum_required(VERSION 3.25)
project(warmstart VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# The static libraries go into the Python module (a shared object) too: position-independent
# always, so that the module and the programs link the same archives (docs/python.md). Without
# -fno-semantic-interposition, -fPIC stops GCC from inlining a file's own global functions, which
# changes where it contracts a*b+c into FMAs and so the rounding (helix.json took 25875 instead of
# 25878 inner iterations); nothing interposes symbols of static archives, so the flag is safe.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fno-semantic-interposition>)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(WarmstartWarnings)
include(WarmstartInstall)  # warmstart_install_library(), warmstart_install_package()

# Dependencies: Debian packages only (scripts/install_deps.sh installs them). Nothing is downloaded.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Cholmod REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
# warmstart/config.h: Eigen's alignment and vector width under the libraries' flags (the ABI guard).
include(WarmstartAbi)

option(WARMSTART_BUILD_TESTS "Build the GoogleTest suites" ON)
option(WARMSTART_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# Folder names (e.g. "gnn;rod") left out of the build, for working on one box at a time.
set(WARMSTART_SKIP_DIRS "" CACHE STRING "Sub-folders to leave out of the build")
# Before any add_subdirectory: examples/ registers a test too (IntegratingExampleRuns), and
# add_test before enable_testing() is silently dropped.
if(WARMSTART_BUILD_TESTS)
  enable_testing()
endif()

# Layer order: warmstart -> gnn -> bridge/adapters -> viewer (the page script) -> apps, bench, tests.
add_subdirectory(warmstart)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/gnn/CMakeLists.txt AND NOT "gnn" IN_LIST WARMSTART_SKIP_DIRS)
  add_subdirectory(gnn)
  add_subdirectory(bridge)
endif()
add_subdirectory(adapters)
# The PETSc plugin (docs/petsc.md), when PETSc and MPI are found; it says why when not.
include(WarmstartPetsc)
if(WARMSTART_HAVE_PETSC)
  add_subdirectory(petsc)
  # The rod network per rank (a rod stage that needs the plugin, so it comes after it).
  if(TARGET rod_learning)
    add_subdirectory(adapters/rod/petsc)
  else()
    message(STATUS "Skipping rod_petsc: it needs rod_learning, which is not built")
  endif()
endif()
# Every library exists now: the package cmake --install writes (find_package(warmstart)).
warmstart_install_package()
add_subdirectory(viewer)
add_subdirectory(apps)
# The Python module (docs/python.md): above the libraries, like the apps; skipped with the reason
# when pybind11 or Debian's Python is missing.
add_subdirectory(python)
add_subdirectory(examples)

if(WARMSTART_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(WarmstartTesting)
  add_subdirectory(tests)
endif()
if(WARMSTART_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
