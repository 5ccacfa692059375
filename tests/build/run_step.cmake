# run(<what> <command...>): runs the command in script mode, stops with <what>, the exit status
# and the output if it fails, and leaves its output (stdout and stderr) in `output` of the caller.
# Included by the build tests' scripts (consumer_test, petsc_consumer_test, skip_dirs_test).
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE result OUTPUT_VARIABLE output
                  ERROR_VARIABLE output)
  if(NOT result EQUAL 0)
    message(FATAL_ERROR "${what} failed (${result}):\n${output}")
  endif()
  set(output "${output}" PARENT_SCOPE)
endfunction()
