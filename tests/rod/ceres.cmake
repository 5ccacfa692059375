# Tests of the Ceres rod step (issue 7). Included from tests/rod/CMakeLists.txt.
if(TARGET rod_ceres)
  warmstart_add_test(NAME rod_ceres_step_test SOURCES rod_ceres_step_test.cc LIBRARIES rod_ceres)
endif()
