# mpiexec -n 2 rodsim evaluate --study heldout must print the serial run's table except for the
# times: three held-out bending-rod scenes shared by two ranks (2 + 1), rank 0 summing them in the
# serial order. Compared: every row's rtol, stopping, guess, iterations, ratio and the guesses'
# errors (the first nine columns); the time columns differ from run to run anyway.
# Usage: cmake -DRODSIM=<exe> -DMPIEXEC=<launcher> -DSOURCE_DIR=<repo> -P this
set(args evaluate --study heldout --scenes 3 --steps 4 --tolerances 1e-3 --stopping per_step
         --models ${SOURCE_DIR}/models/bending.json)
execute_process(COMMAND ${RODSIM} ${args} RESULT_VARIABLE result OUTPUT_VARIABLE serial
                ERROR_VARIABLE stderr)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "serial rodsim evaluate failed (${result}): ${stderr}")
endif()
execute_process(COMMAND ${MPIEXEC} -n 2 ${RODSIM} ${args} RESULT_VARIABLE result
                OUTPUT_VARIABLE ranks ERROR_VARIABLE stderr)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "mpiexec -n 2 rodsim evaluate failed (${result}): ${stderr}")
endif()
function(table_without_times text out)
  string(REGEX MATCHALL "\\| 1e-03 [^\n]*" rows "${text}")
  set(kept "")
  foreach(row ${rows})
    # The last four columns (guess ms, projection ms, projection ratio, step ms) go.
    string(REGEX REPLACE "\\|[^|]*\\|[^|]*\\|[^|]*\\|[^|]*\\|[^|]*$" "|" row "${row}")
    list(APPEND kept "${row}")
  endforeach()
  set(${out} "${kept}" PARENT_SCOPE)
endfunction()
table_without_times("${serial}" serial_rows)
table_without_times("${ranks}" rank_rows)
list(LENGTH serial_rows count)
if(count LESS 4)
  message(FATAL_ERROR "expected the guess table, got ${count} rows:\n${serial}")
endif()
if(NOT serial_rows STREQUAL rank_rows)
  message(FATAL_ERROR "the tables differ:\nserial:\n${serial}\nmpiexec -n 2:\n${ranks}")
endif()
message(STATUS "mpiexec -n 2 rodsim evaluate printed the serial table (${count} rows, times aside)")
