# rod_petsc: the rod network's guess per rank with its halo, for the PETSc KSPGuess type
# "warmstart" (docs/petsc.md). A stage of the rod adapter above learning that also sees the PETSc
# plugin, so it is added after petsc/ and only when the plugin is built. Not installed (the
# plugin's export set would need the rod targets; nothing outside this build uses it yet).
add_library(rod_petsc src/rod_petsc_learned_guess.cc)
target_include_directories(rod_petsc PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(rod_petsc PUBLIC rod_learning warmstart_petsc PRIVATE warmstart_flags)
