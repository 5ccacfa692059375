# mpiexec -n 2 rodsim generate must write the serial run's file byte for byte: five trajectories
# (an uneven split, 2 + 3) of bending rods, projection blocks and CG-driven trajectories (whose
# tolerance depends on the trajectory's global index), each run in its own folder with the same
# --out name (the command line is part of the file's metadata). Bending rods, not helices: helix
# data built with -march=native on AVX-512 depend in their last bits on where blocks lie in memory
# (docs/learned_warm_start.md), which differs from process to process.
# Usage: cmake -DRODSIM=<exe> -DMPIEXEC=<launcher> -DOUTPUT_DIR=<dir> -P this
file(REMOVE_RECURSE ${OUTPUT_DIR})
file(MAKE_DIRECTORY ${OUTPUT_DIR}/serial ${OUTPUT_DIR}/ranks)
set(args generate --scenario bending_rod --out data.bin --trajectories 5 --steps 3 --threads 1
         --system-blocks --cg-tolerances 1e-3,1e-6)
execute_process(COMMAND ${RODSIM} ${args} WORKING_DIRECTORY ${OUTPUT_DIR}/serial
                RESULT_VARIABLE result ERROR_VARIABLE stderr OUTPUT_VARIABLE stdout)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "serial rodsim generate failed (${result}): ${stderr}")
endif()
execute_process(COMMAND ${MPIEXEC} -n 2 ${RODSIM} ${args} WORKING_DIRECTORY ${OUTPUT_DIR}/ranks
                RESULT_VARIABLE result ERROR_VARIABLE stderr OUTPUT_VARIABLE stdout)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "mpiexec -n 2 rodsim generate failed (${result}): ${stderr}")
endif()
# Progress comes from rank 0 alone, about its own shard (2 of the 5 trajectories).
if(NOT stderr MATCHES "rank 0 \\(of 2\\): trajectory 2/2" OR stderr MATCHES "trajectory 3/3")
  message(FATAL_ERROR "expected the progress of rank 0 only:\n${stderr}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${OUTPUT_DIR}/serial/data.bin
                        ${OUTPUT_DIR}/ranks/data.bin RESULT_VARIABLE different)
if(different)
  message(FATAL_ERROR "the data set of mpiexec -n 2 differs from the serial one")
endif()
message(STATUS "mpiexec -n 2 rodsim generate wrote the serial run's bytes")
