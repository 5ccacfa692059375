# Tests of the springs adapter: kernels, model, the Newton system, the step against theory, and
# the graph encoding of the learned path, and the adapter conformance suite on systems recorded
# from its simulations.
warmstart_add_test(NAME spring_kernels_test SOURCES spring_kernels_test.cc LIBRARIES springs)
warmstart_add_test(NAME spring_model_test SOURCES spring_model_test.cc LIBRARIES springs)
warmstart_add_test(NAME spring_system_test SOURCES spring_system_test.cc LIBRARIES springs)
warmstart_add_test(NAME spring_simulator_test SOURCES spring_simulator_test.cc LIBRARIES springs)
warmstart_add_test(NAME springs_adapter_conformance_test
                   SOURCES springs_adapter_conformance_test.cc LIBRARIES springs_learning)
if(TARGET springs_adapter_conformance_test)  # not built without gnn (WARMSTART_SKIP_DIRS)
  target_include_directories(springs_adapter_conformance_test
                             PRIVATE ${PROJECT_SOURCE_DIR}/tests/conformance)
endif()
warmstart_add_test(NAME spring_graph_test SOURCES spring_graph_test.cc LIBRARIES springs_learning)
