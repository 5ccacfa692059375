# rodsim: simulate scenes, write summary/trajectory/plot, print measurement tables.
if(NOT TARGET rod OR NOT TARGET rod_data)
  message(STATUS "Skipping rodsim: it needs the rod and rod_data targets, which are not built")
  return()
endif()
add_executable(rodsim main.cc evaluate.cc learning.cc svg_plot.cc sweep.cc)
target_link_libraries(rodsim PRIVATE rod rod_data nlohmann_json::nlohmann_json warmstart_flags)
