# warmstart_add_test(NAME <target> SOURCES <files...> LIBRARIES <targets...>)
# Builds one GoogleTest executable into <build>/bin and registers each of its tests with ctest.
# A test whose libraries are not built (WARMSTART_SKIP_DIRS) is skipped with a message.
include(GoogleTest)
function(warmstart_add_test)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBRARIES" ${ARGN})
  foreach(library ${ARG_LIBRARIES})
    if(NOT TARGET ${library})
      message(STATUS "Skipping ${ARG_NAME}: it needs ${library}, which is not built")
      return()
    endif()
  endforeach()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBRARIES} GTest::gtest GTest::gtest_main
                        warmstart_flags)
  gtest_discover_tests(${ARG_NAME} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "WARMSTART_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()
