# springsim: the springs adapter's cloth and chain, per-step lines or the measurement table of
# docs/adding_an_adapter.md.
add_executable(springsim springsim.cc)
target_link_libraries(springsim PRIVATE springs warmstart_flags)
