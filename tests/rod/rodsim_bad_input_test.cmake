# Runs rodsim on one bad input and checks that it exits non-zero, prints a message naming the
# file and key, and writes no output file.
# Usage: cmake -DRODSIM=<exe> -DSCENE=<file> -DEXPECT=<text|text...> -DOUTPUT_DIR=<dir>
#              [-DEXTRA=<arg|arg...>] -P this.cmake
string(REPLACE "|" ";" EXPECT "${EXPECT}")
string(REPLACE "|" ";" EXTRA "${EXTRA}")
file(REMOVE_RECURSE ${OUTPUT_DIR})
file(MAKE_DIRECTORY ${OUTPUT_DIR})
execute_process(
  COMMAND ${RODSIM} simulate --scene ${SCENE} --summary ${OUTPUT_DIR}/summary.json
          --trajectory ${OUTPUT_DIR}/trajectory.json --plot ${OUTPUT_DIR}/plot.svg ${EXTRA}
  RESULT_VARIABLE result ERROR_VARIABLE stderr OUTPUT_VARIABLE stdout)
if(result EQUAL 0)
  message(FATAL_ERROR "rodsim accepted ${SCENE}")
endif()
foreach(part ${EXPECT})
  string(FIND "${stderr}" "${part}" position)
  if(position EQUAL -1)
    message(FATAL_ERROR "message does not mention '${part}': ${stderr}")
  endif()
endforeach()
file(GLOB written ${OUTPUT_DIR}/*)
if(written)
  message(FATAL_ERROR "rodsim wrote ${written} for bad input")
endif()
message(STATUS "rejected as expected: ${stderr}")
