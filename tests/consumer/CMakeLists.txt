# A program that uses warmstart the way a user would: from an installed tree, through
# find_package(warmstart), with none of the project's flags (CMAKE_BUILD_TYPE empty, the
# compiler's defaults). What it must compile with comes from the targets it links. Built and run
# by the InstalledTreeBuildsAConsumer test (tests/build/).
cmake_minimum_required(VERSION 3.25)
project(warmstart_consumer LANGUAGES CXX)

find_package(warmstart REQUIRED)

add_executable(consumer consumer.cc)
target_link_libraries(consumer PRIVATE warmstart::rod warmstart::warmstart)
