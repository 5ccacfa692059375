# Unit tests of the warmstart library, one executable per unit.
foreach(unit conjugate_gradient deflated_conjugate_gradient gauss_seidel cholmod_solver block_cholesky_solver warm_start classical_warm_starts
             eigen_style inner_stopping outer_loop unknown_layout option_schema)
  warmstart_add_test(NAME ${unit}_test SOURCES ${unit}_test.cc
                     LIBRARIES warmstart warmstart_testing)
endforeach()
warmstart_add_test(NAME nonlinear_least_squares_test SOURCES nonlinear_least_squares_test.cc
                   LIBRARIES warmstart_ceres)
