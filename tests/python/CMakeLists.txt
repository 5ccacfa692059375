# The Python module's tests (pytest, run by ctest with Debian's interpreter): solvers and warm
# starts against the library called from C++ (reference_solves), bad input, the graph network, and
# the rod simulator against `rodsim simulate` bit for bit. Skipped with the reason when the module
# is not built or the interpreter lacks numpy, scipy or pytest.
get_property(python_reason GLOBAL PROPERTY WARMSTART_PYTHON_MISSING_REASON)
if(NOT TARGET warmstart_python)
  message(STATUS "Skipping the Python tests: the module is not built (${python_reason})")
  return()
endif()
get_property(packages_reason GLOBAL PROPERTY WARMSTART_PYTHON_TESTS_MISSING_REASON)
if(packages_reason)
  message(WARNING "Skipping the Python tests: ${packages_reason}")
  return()
endif()

add_executable(reference_solves reference_solves.cc)
target_link_libraries(reference_solves PRIVATE warmstart warmstart_flags)

set(python_test_environment
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python"
    "WARMSTART_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    "WARMSTART_BINARY_DIR=${CMAKE_BINARY_DIR}"
    "PYTHONDONTWRITEBYTECODE=1")
# torch is optional (the interop only): without it that one test is left out, with the reason.
set(test_files solvers warm_starts network rod install)
execute_process(COMMAND ${WARMSTART_PYTHON_EXECUTABLE} -c "import torch"
                RESULT_VARIABLE no_torch OUTPUT_QUIET ERROR_QUIET)
if(no_torch)
  message(STATUS "Skipping PythonPytorch: ${WARMSTART_PYTHON_EXECUTABLE} cannot import torch "
                 "(Debian: python3-torch; scripts/install_deps.sh --test installs it)")
  if(EXISTS /var/lib/dpkg/status)
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS /var/lib/dpkg/status)
  endif()
else()
  list(APPEND test_files pytorch)
endif()
# One ctest per test file, so that `ctest -L python` runs them all and each can run alone.
foreach(name ${test_files})
  string(REPLACE "_" ";" words ${name})
  set(test_name "Python")
  foreach(word ${words})
    string(SUBSTRING ${word} 0 1 first)
    string(TOUPPER ${first} first)
    string(SUBSTRING ${word} 1 -1 rest)
    string(APPEND test_name "${first}${rest}")
  endforeach()
  add_test(NAME ${test_name}
           COMMAND ${WARMSTART_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(${test_name} PROPERTIES ENVIRONMENT "${python_test_environment}"
                                               LABELS python)
endforeach()
