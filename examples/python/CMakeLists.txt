# The Python examples (docs/python.md), run by ctest so that they keep working; skipped with the
# module (python/CMakeLists.txt says why).
get_property(packages_reason GLOBAL PROPERTY WARMSTART_PYTHON_TESTS_MISSING_REASON)
if(NOT TARGET warmstart_python OR NOT WARMSTART_BUILD_TESTS OR packages_reason)
  return()
endif()
set(examples warm_started_sequence rod_from_python)
execute_process(COMMAND ${WARMSTART_PYTHON_EXECUTABLE} -c "import torch"
                RESULT_VARIABLE no_torch OUTPUT_QUIET ERROR_QUIET)
if(NOT no_torch)
  list(APPEND examples train_in_pytorch)
endif()
# Small sizes: the tests check that the examples run, not what they measure.
set(arguments_warm_started_sequence --side 32 --systems 8)
set(arguments_rod_from_python --out ${CMAKE_CURRENT_BINARY_DIR}/rod_from_python.svg
    --trajectory ${CMAKE_CURRENT_BINARY_DIR}/rod_from_python.json)
set(arguments_train_in_pytorch --trajectories 2 --steps 10 --epochs 1
    --out ${CMAKE_CURRENT_BINARY_DIR}/torch_model.json --rodsim ${CMAKE_BINARY_DIR}/bin/rodsim)
foreach(example ${examples})
  set(arguments ${arguments_${example}})
  add_test(NAME PythonExample_${example}
           COMMAND ${WARMSTART_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/${example}.py ${arguments})
  set_tests_properties(PythonExample_${example} PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1" LABELS python)
endforeach()
