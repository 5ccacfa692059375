# Iterations and time per step of the Ceres rod step for each start, beside the XPBD step with the
# direct and the CG projection solvers (docs/ceres.md). A plain program printing a table.
if(TARGET rod_ceres)
  add_executable(rod_ceres_bench rod_ceres_bench.cc)
  target_link_libraries(rod_ceres_bench PRIVATE rod_ceres rod_solve warmstart_flags)
endif()
