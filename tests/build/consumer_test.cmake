# Configures, builds and runs tests/consumer against the installed tree in <PREFIX>, in a fresh
# <BINARY_DIR>, with no build type and no flags of the project, then checks what it printed.
# Usage: cmake -DPREFIX=<dir> -DSOURCE_DIR=<tests/consumer> -DBINARY_DIR=<dir>
#              -DCXX_COMPILER=<c++> -DGENERATOR=<name> -DSCENE=<scene.json> -P consumer_test.cmake
include("${CMAKE_CURRENT_LIST_DIR}/run_step.cmake")

file(REMOVE_RECURSE "${BINARY_DIR}")
run("configuring the consumer" "${CMAKE_COMMAND}" -S "${SOURCE_DIR}" -B "${BINARY_DIR}"
    -G "${GENERATOR}" -DCMAKE_PREFIX_PATH=${PREFIX} -DCMAKE_CXX_COMPILER=${CXX_COMPILER})
run("building the consumer" "${CMAKE_COMMAND}" --build "${BINARY_DIR}")
run("running the consumer" "${BINARY_DIR}/consumer" "${SCENE}")
message(STATUS "${output}")
string(CONCAT solve_line "warmstart: conjugate_gradient[^\n]*, [0-9]+ iterations cold, "
              "[0-9]+ warm from previous")
string(CONCAT rod_line "rod: 30 segments, 5 steps with [^\n]*, [0-9]+ inner iterations, "
              "free end fell 0\\.[0-9]+ m")
if(NOT output MATCHES "${solve_line}")
  message(FATAL_ERROR "the consumer's solve line is missing or different:\n${output}")
endif()
if(NOT output MATCHES "${rod_line}")
  message(FATAL_ERROR "the consumer's rod line is missing or different:\n${output}")
endif()
