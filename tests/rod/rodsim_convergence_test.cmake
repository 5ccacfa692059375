# A step that ends above solver.constraint_tolerance is never silent: without --strict rodsim
# warns on stderr and exits 0, with --strict it exits 3; both write the outputs and mark them
# unconverged. With enough outer iterations the same run converges and --strict exits 0. A step
# whose scaled residual ends at 1 or more is reported as diverged, with or without a tolerance.
# The scene is the soft rod (E = 1e4 Pa, h = 0.02 s): with a cap of 4 outer iterations some steps
# between 38 and 53 end above 1e-5 (measured: 17 of the first 60), with 25 none do.
# Usage: cmake -DRODSIM=<exe> -DSCENE=<soft_rod_length.json> -DOUTPUT_DIR=<dir> -P this.cmake
file(REMOVE_RECURSE ${OUTPUT_DIR})
file(MAKE_DIRECTORY ${OUTPUT_DIR})

function(run name expected_result)
  execute_process(
    COMMAND ${RODSIM} simulate --scene ${SCENE} --steps 60 --quiet ${ARGN}
            --summary ${OUTPUT_DIR}/${name}.summary.json
            --trajectory ${OUTPUT_DIR}/${name}.trajectory.json
    RESULT_VARIABLE result ERROR_VARIABLE stderr)
  if(NOT result EQUAL expected_result)
    message(FATAL_ERROR "${name}: rodsim exited ${result}, expected ${expected_result}: ${stderr}")
  endif()
  set(stderr "${stderr}" PARENT_SCOPE)
  file(READ ${OUTPUT_DIR}/${name}.summary.json summary)
  set(summary "${summary}" PARENT_SCOPE)
  file(READ ${OUTPUT_DIR}/${name}.trajectory.json trajectory)
  set(trajectory "${trajectory}" PARENT_SCOPE)
endfunction()

function(expect_json document expected)
  string(JSON value GET "${document}" ${ARGN})
  if(NOT "${value}" STREQUAL "${expected}")
    message(FATAL_ERROR "${ARGN} = ${value}, expected ${expected}")
  endif()
endfunction()

# Capped at 4: warned, exit 0, outputs say unconverged.
run(capped 0 --outer-iterations 4)
set(capped_summary "${summary}")
foreach(part "warning" "ended above solver.constraint_tolerance" "outer_iterations (now 4)")
  string(FIND "${stderr}" "${part}" position)
  if(position EQUAL -1)
    message(FATAL_ERROR "the warning does not mention '${part}': ${stderr}")
  endif()
endforeach()
expect_json("${summary}" OFF convergence converged)
expect_json("${trajectory}" OFF converged)
string(JSON unconverged GET "${summary}" convergence unconverged_steps)
string(JSON first GET "${summary}" convergence first_unconverged_step)
string(JSON worst GET "${summary}" convergence worst_residual)
string(JSON first_flag GET "${summary}" series converged ${first})
if(unconverged LESS 1 OR NOT first_flag EQUAL 0)
  message(FATAL_ERROR "unconverged_steps ${unconverged}, series.converged[${first}] ${first_flag}")
endif()
if(NOT worst GREATER 1e-5)
  message(FATAL_ERROR "worst_residual ${worst} is not above the tolerance 1e-5")
endif()
string(JSON outer GET "${summary}" outer_iterations per_step ${first})
if(NOT outer EQUAL 4)
  message(FATAL_ERROR "an unconverged step ran ${outer} outer iterations, not the cap 4")
endif()

# The same with --strict: exit 3, the outputs are still written and say unconverged.
run(strict 3 --outer-iterations 4 --strict)
string(FIND "${stderr}" "error" position)
if(position EQUAL -1)
  message(FATAL_ERROR "--strict did not report an error: ${stderr}")
endif()
expect_json("${summary}" ON strict)
expect_json("${summary}" OFF convergence converged)
expect_json("${trajectory}" OFF converged)

# With the default cap (25) every step converges: --strict exits 0 and nothing is warned.
run(converged 0 --strict)
if(NOT "${stderr}" STREQUAL "")
  message(FATAL_ERROR "a converged run wrote to stderr: ${stderr}")
endif()
expect_json("${summary}" ON convergence converged)
expect_json("${summary}" 0 convergence unconverged_steps)
expect_json("${trajectory}" ON converged)
expect_json("${summary}" 0 convergence diverged_steps)
string(JSON first_diverged_type TYPE "${summary}" convergence first_diverged_step)
if(NOT first_diverged_type STREQUAL "NULL")
  message(FATAL_ERROR "first_diverged_step is ${first_diverged_type}, expected null")
endif()
# The capped run missed the tolerance without diverging (its worst residual is far below 1).
expect_json("${capped_summary}" 0 convergence diverged_steps)

# One nonlinear Gauss-Seidel sweep per step diverges: the rod ends 93% longer, scaled residuals
# up to 3.9 (measured). Reported as diverged on stderr and in the summary, exit 0 (no --strict).
run(diverged 0 --solver xpbd_gauss_seidel --outer-iterations 1)
foreach(part "warning" "diverged" "scaled residual >= 1")
  string(FIND "${stderr}" "${part}" position)
  if(position EQUAL -1)
    message(FATAL_ERROR "the divergence warning does not mention '${part}': ${stderr}")
  endif()
endforeach()
string(JSON diverged GET "${summary}" convergence diverged_steps)
string(JSON first_diverged GET "${summary}" convergence first_diverged_step)
string(JSON residual GET "${summary}" series residual ${first_diverged})
if(diverged LESS 1 OR residual LESS 1)
  message(FATAL_ERROR "diverged_steps ${diverged}, residual at step ${first_diverged} ${residual}")
endif()
message(STATUS "unconverged steps reported (${unconverged}, worst ${worst}); --strict exits 3; "
               "${diverged} diverged steps reported")
