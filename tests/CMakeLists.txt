# Every sub-folder with a CMakeLists.txt is one box of this layer (see docs/architecture.md).
file(GLOB children LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT children)
# tests/consumer is a project of its own, built against the installed tree by tests/build.
list(REMOVE_ITEM children consumer)
foreach(child ${children})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${child}/CMakeLists.txt AND NOT child IN_LIST WARMSTART_SKIP_DIRS)
    add_subdirectory(${child})
  endif()
endforeach()

add_test(NAME LayeringIsOneDirectional
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -P ${PROJECT_SOURCE_DIR}/cmake/CheckLayering.cmake)
# The check itself must catch violations: a fixture tree with one of each kind.
add_test(NAME LayeringCheckCatchesViolations
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/layering/violating
                 -P ${PROJECT_SOURCE_DIR}/cmake/CheckLayering.cmake)
set_tests_properties(LayeringCheckCatchesViolations PROPERTIES PASS_REGULAR_EXPRESSION
  "uses_gnn.cc: #include \"gnn/graph.h\".*uses_rod.cc: #include \"rod/rod_model.h\".*uses_learning.cc: #include \"rod/rod_learned_warm_start.h\" \\(a stage above this one\\)")
