# Runs a shipped model on the default scene beside the zero guess and checks what a working model
# gives: every solve converged, none failed, no fallback, the learned guess named, the rod's length
# kept, and no more than 1.25x the zero guess's iterations (measured 0.98x to 1.06x for the three
# shipped models over these 20 steps; a model whose guesses were far off costs more, the
# safeguard only stops non-finite ones).
# Usage: cmake -DRODSIM=<exe> -DSCENE=<file> -DMODEL=<file> -DOUTPUT_DIR=<dir> -P this
file(REMOVE_RECURSE ${OUTPUT_DIR})
file(MAKE_DIRECTORY ${OUTPUT_DIR})
foreach(run zero model)
  set(extra "")
  if(run STREQUAL "model")
    set(extra --model ${MODEL})
  endif()
  execute_process(
    COMMAND ${RODSIM} simulate --scene ${SCENE} --steps 20 --quiet ${extra}
            --summary ${OUTPUT_DIR}/${run}.json
    RESULT_VARIABLE result ERROR_VARIABLE stderr)
  if(NOT result EQUAL 0)
    message(FATAL_ERROR "rodsim (${run}) failed with ${result}: ${stderr}")
  endif()
  file(READ ${OUTPUT_DIR}/${run}.json summary_${run})
  string(JSON iterations_${run} GET "${summary_${run}}" iterations total)
endforeach()
set(summary "${summary_model}")
foreach(check "finite;ON" "unconverged_solves;0" "failed_solves;0" "model_fallback;")
  list(GET check 0 key)
  list(LENGTH check length)
  set(expected "")
  if(length GREATER 1)
    list(GET check 1 expected)
  endif()
  string(JSON value GET "${summary}" ${key})
  if(NOT "${value}" STREQUAL "${expected}")
    message(FATAL_ERROR "${MODEL}: summary ${key} is '${value}', expected '${expected}'")
  endif()
endforeach()
string(JSON warm_start GET "${summary}" warm_start)
if(NOT warm_start MATCHES "^learned\\(rod\\)")
  message(FATAL_ERROR "${MODEL}: warm start '${warm_start}' is not the learned one")
endif()
# The rod is inextensible: CG to 1e-6 keeps its length within ~1e-7; 1e-5 is a 100x margin.
string(JSON length_change GET "${summary}" max_relative_length_change 0)
if(length_change GREATER 1e-5)
  message(FATAL_ERROR "${MODEL}: relative length change ${length_change} > 1e-5")
endif()
math(EXPR model_times_4 "4 * ${iterations_model}")
math(EXPR zero_times_5 "5 * ${iterations_zero}")
if(model_times_4 GREATER zero_times_5)
  message(FATAL_ERROR "${MODEL}: ${iterations_model} inner iterations, more than 1.25x the zero "
                      "guess's ${iterations_zero}")
endif()
message(STATUS "${MODEL}: ${iterations_model} iterations (zero guess ${iterations_zero})")
