# Tests of the graph network library (one executable per unit, named gnn_<unit>_test).
foreach(unit graph graph_hierarchy normalizer graph_network inference_workspace backpropagation loss adam trainer
        model_file)
  warmstart_add_test(NAME gnn_${unit}_test SOURCES ${unit}_test.cc LIBRARIES gnn)
endforeach()
