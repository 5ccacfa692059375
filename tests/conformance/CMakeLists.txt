# Conformance suites (typed tests) that every solver and every warm start must pass.
warmstart_add_test(NAME solver_conformance_test SOURCES solver_conformance_test.cc
                   LIBRARIES warmstart warmstart_testing)
target_include_directories(solver_conformance_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
warmstart_add_test(NAME warm_start_conformance_test SOURCES warm_start_conformance_test.cc
                   LIBRARIES warmstart warmstart_testing)
target_include_directories(warm_start_conformance_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
