# The Python module `warmstart` (docs/python.md): the solvers, warm starts, graph network and rod
# simulator for numpy and scipy. A box above the libraries, like the apps: nothing includes it.
# Built into <build>/python/warmstart (PYTHONPATH=<build>/python) and installed by cmake --install
# into <prefix>/${WARMSTART_PYTHON_INSTALL_DIR}/warmstart. Needs Debian's Python with its headers
# (python3-dev) and pybind11-dev, which scripts/install_deps.sh --test installs; without them it is
# left out with the reason, and so are its tests.
set(python_reason "")
if("python" IN_LIST WARMSTART_SKIP_DIRS)
  set(python_reason "python is in WARMSTART_SKIP_DIRS")
else()
  foreach(library warmstart gnn bridge rod rod_data)
    if(NOT TARGET ${library} AND NOT python_reason)
      set(python_reason "it needs ${library}, which is not built")
    endif()
  endforeach()
endif()
if(NOT python_reason)
  # The python3 first on PATH may be another interpreter (pyenv, a virtualenv) without Debian's
  # numpy and scipy: prefer Debian's unless the caller names one (-DPython3_EXECUTABLE=...).
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for")
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
  if(NOT Python3_Development.Module_FOUND)
    set(python_reason "the headers of ${Python3_EXECUTABLE} were not found "
                      "(Debian: python3-dev; scripts/install_deps.sh --test installs it)")
    string(CONCAT python_reason ${python_reason})
  else()
    find_package(pybind11 CONFIG QUIET)
    if(NOT pybind11_FOUND)
      set(python_reason "pybind11 was not found "
                        "(Debian: pybind11-dev; scripts/install_deps.sh --test installs it)")
      string(CONCAT python_reason ${python_reason})
    endif()
  endif()
endif()
set_property(GLOBAL PROPERTY WARMSTART_PYTHON_MISSING_REASON "${python_reason}")
if(python_reason)
  # Configure again once packages are installed (scripts/run_tests.sh installs them after the main
  # job configured the build): dpkg's status file changes with every installation.
  if(EXISTS /var/lib/dpkg/status)
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS /var/lib/dpkg/status)
  endif()
  message(WARNING "python: the module is not built: ${python_reason}. Its tests are skipped.")
  return()
endif()
message(STATUS "python: building the module for ${Python3_EXECUTABLE} (${Python3_VERSION})")
set(WARMSTART_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE INTERNAL "")
# What the tests and examples need besides the module (tests/python, examples/python).
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy, scipy.sparse, pytest"
                RESULT_VARIABLE missing OUTPUT_QUIET ERROR_QUIET)
if(missing)
  string(CONCAT tests_reason "${Python3_EXECUTABLE} cannot import numpy, scipy and pytest "
         "(Debian: python3-numpy python3-scipy python3-pytest; scripts/install_deps.sh --test "
         "installs them)")
  set_property(GLOBAL PROPERTY WARMSTART_PYTHON_TESTS_MISSING_REASON "${tests_reason}")
  if(EXISTS /var/lib/dpkg/status)  # configure again once they are installed
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS /var/lib/dpkg/status)
  endif()
endif()

# Debian's layout (/usr/lib/python3/dist-packages); under another prefix set PYTHONPATH to it.
set(WARMSTART_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "Where cmake --install puts the warmstart package, relative to the prefix")
set(package_dir ${CMAKE_BINARY_DIR}/python/warmstart)

# NO_EXTRAS: no link-time optimisation or stripping, so that the module runs exactly the code the
# programs run (the rod test compares it with rodsim bit for bit).
pybind11_add_module(warmstart_python MODULE NO_EXTRAS
  src/module.cc
  src/matrix_operator.cc
  src/solver_bindings.cc
  src/warm_start_bindings.cc
  src/network_bindings.cc
  src/rod_bindings.cc
  src/dataset_bindings.cc)
target_include_directories(warmstart_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(warmstart_python PRIVATE warmstart bridge gnn rod rod_data warmstart_flags)
set_target_properties(warmstart_python PROPERTIES
  OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${package_dir}
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)

# The pure-Python part of the package, copied next to the extension at build time.
file(GLOB package_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/warmstart/*.py)
set(copied_sources "")
foreach(source ${package_sources})
  get_filename_component(name ${source} NAME)
  add_custom_command(OUTPUT ${package_dir}/${name}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${source} ${package_dir}/${name}
                     DEPENDS ${source} VERBATIM)
  list(APPEND copied_sources ${package_dir}/${name})
endforeach()
add_custom_target(warmstart_python_sources DEPENDS ${copied_sources})
add_dependencies(warmstart_python warmstart_python_sources)

# Component "python": part of a plain cmake --install, or alone with --component python.
install(TARGETS warmstart_python LIBRARY DESTINATION ${WARMSTART_PYTHON_INSTALL_DIR}/warmstart
        COMPONENT python)
install(FILES ${package_sources} DESTINATION ${WARMSTART_PYTHON_INSTALL_DIR}/warmstart
        COMPONENT python)
