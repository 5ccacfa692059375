if(TARGET bridge)  # the bridge is built only with gnn
  warmstart_add_test(NAME learned_warm_start_test SOURCES learned_warm_start_test.cc
                     LIBRARIES bridge warmstart_testing)
  target_include_directories(learned_warm_start_test PRIVATE
                             ${PROJECT_SOURCE_DIR}/tests/conformance)
endif()
