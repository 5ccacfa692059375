# Installs the build tree <BUILD_DIR> into a fresh <PREFIX> (cmake --install) and checks that the
# package files, the generated ABI header and a header of each box arrived, and that no build-only
# target or warning flag was exported.
# With WITH_PETSC=ON (the PETSc plugin was built) it checks the plugin's component too: its export
# set, the shipped PETSc finder and its public headers, and that its private ones stayed behind.
# Usage: cmake -DBUILD_DIR=<build> -DPREFIX=<dir> [-DWITH_PETSC=ON] -P install_tree.cmake
file(REMOVE_RECURSE "${PREFIX}")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${PREFIX}"
                RESULT_VARIABLE result OUTPUT_VARIABLE output ERROR_VARIABLE output)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "cmake --install ${BUILD_DIR} --prefix ${PREFIX} failed:\n${output}")
endif()
file(GLOB_RECURSE config "${PREFIX}/*/warmstartConfig.cmake")
if(NOT config)
  message(FATAL_ERROR "no warmstartConfig.cmake under ${PREFIX}")
endif()
get_filename_component(config_dir "${config}" DIRECTORY)
foreach(file ${config_dir}/warmstartConfigVersion.cmake ${config_dir}/warmstartTargets.cmake
             ${config_dir}/FindCholmod.cmake ${config_dir}/WarmstartCeres.cmake
             ${PREFIX}/include/warmstart/config.h ${PREFIX}/include/warmstart/types.h
             ${PREFIX}/include/warmstart/nonlinear_least_squares.h ${PREFIX}/include/gnn/graph.h
             ${PREFIX}/include/bridge/learned_warm_start.h ${PREFIX}/include/rod/rod_model.h
             ${PREFIX}/include/rod/scene_stepper.h)
  if(NOT EXISTS "${file}")
    message(FATAL_ERROR "cmake --install did not install ${file}")
  endif()
endforeach()
if(WITH_PETSC)
  foreach(file ${config_dir}/warmstartPetscTargets.cmake ${config_dir}/WarmstartPetscLibrary.cmake
               ${PREFIX}/include/warmstart_petsc/warm_start_guess.h
               ${PREFIX}/include/warmstart_petsc/eigen_conversion.h
               ${PREFIX}/include/warmstart_petsc/stopping_rule.h)
    if(NOT EXISTS "${file}")
      message(FATAL_ERROR "cmake --install did not install ${file} (the PETSc plugin is built)")
    endif()
  endforeach()
  file(GLOB_RECURSE private_headers "${PREFIX}/include/*distributed_span.h")
  if(private_headers)
    message(FATAL_ERROR "the PETSc plugin's private header was installed: ${private_headers}")
  endif()
  file(READ "${config_dir}/warmstartPetscTargets.cmake" petsc_targets)
  foreach(leak warmstart_flags -Wall "${BUILD_DIR}")
    string(FIND "${petsc_targets}" "${leak}" at)
    if(NOT at EQUAL -1)
      message(FATAL_ERROR "the PETSc plugin's exported target mentions ${leak} (build-only)")
    endif()
  endforeach()
endif()
if(EXISTS "${PREFIX}/include/warmstart/test_problems.h")
  message(FATAL_ERROR "test_problems.h (warmstart_testing, build-only) was installed")
endif()
file(READ "${config_dir}/warmstartTargets.cmake" targets)
foreach(leak warmstart_flags warmstart_testing -Wall)
  if(targets MATCHES "${leak}")
    message(FATAL_ERROR "the exported targets mention ${leak}, which is build-only")
  endif()
endforeach()
message(STATUS "Installed into ${PREFIX}")
