# springs: an implicit (backward Euler) mass-spring simulator, chains and cloth patches, over
# warmstart's generic outer loop: the second adapter, proving the library's interfaces.
add_library(springs
  src/spring_kernels.cc
  src/spring_model.cc
  src/spring_simulator.cc
  src/spring_system.cc
)
target_include_directories(springs PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                          $<INSTALL_INTERFACE:include>)
target_link_libraries(springs PUBLIC warmstart Eigen3::Eigen
                      PRIVATE $<BUILD_INTERFACE:warmstart_flags>)
warmstart_install_library(springs HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/include)

# springs_learning: the graph encoding that plugs a graph network into the springs step through
# bridge::LearnedWarmStart. Its own folder and include path, so that `springs` neither links nor
# exposes the network.
if(TARGET bridge)
  add_library(springs_learning learning/src/spring_graph.cc)
  target_include_directories(springs_learning
                             PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/learning/include>
                                    $<INSTALL_INTERFACE:include>)
  target_link_libraries(springs_learning PUBLIC springs bridge
                        PRIVATE $<BUILD_INTERFACE:warmstart_flags>)
  warmstart_install_library(springs_learning
                            HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/learning/include)
else()
  message(STATUS "Skipping springs_learning: it needs bridge, which is not built")
endif()
