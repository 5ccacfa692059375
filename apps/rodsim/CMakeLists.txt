# rodsim: simulate scenes, write summary/trajectory/plot, print measurement tables.
add_executable(rodsim main.cc evaluate.cc learning.cc svg_plot.cc sweep.cc)
target_link_libraries(rodsim PRIVATE rod rod_ceres nlohmann_json::nlohmann_json warmstart_flags)
