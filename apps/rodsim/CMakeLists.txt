# rodsim: simulate scenes, write summary/trajectory/plot/viewer page, print measurement tables.
if(NOT TARGET rod OR NOT TARGET rod_data)
  message(STATUS "Skipping rodsim: it needs the rod and rod_data targets, which are not built")
  return()
endif()
add_executable(rodsim main.cc evaluate.cc learning.cc svg_plot.cc sweep.cc view.cc)
target_link_libraries(rodsim PRIVATE rod rod_data nlohmann_json::nlohmann_json warmstart_flags)
# The viewer page script (viewer/), when it could be built; else rodsim view says why not.
if(TARGET viewer_bundle)
  target_link_libraries(rodsim PRIVATE viewer_bundle)
  target_compile_definitions(rodsim PRIVATE WARMSTART_HAVE_VIEWER=1)
else()
  get_property(viewer_reason GLOBAL PROPERTY WARMSTART_VIEWER_MISSING_REASON)
  target_compile_definitions(rodsim PRIVATE WARMSTART_HAVE_VIEWER=0
                             "WARMSTART_VIEWER_MISSING_REASON=\"${viewer_reason}\"")
endif()
