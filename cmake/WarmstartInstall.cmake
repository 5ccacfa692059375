# Install and export rules: every library target, its headers, and the CMake package
# (find_package(warmstart) -> warmstart::<target>; docs/architecture.md, "Installing and
# consuming"). Each library calls warmstart_install_library() where it is defined; the top level
# calls warmstart_install_package() once every target exists.
#
# What the exported targets carry: their include folder, C++20, and the code-generation flags of
# the build (warmstart::codegen, e.g. -march=native), which are part of the libraries' ABI
# (warmstart/config.h, checked by warmstart/types.h). The warning flags (warmstart_flags) are
# linked as $<BUILD_INTERFACE:...> and stay in the build tree. warmstart_testing is not installed:
# its generators serve the project's tests, benchmarks and examples, not users' solves.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(WARMSTART_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/warmstart)

# warmstart_install_library(<target> HEADERS <folder> [EXCLUDE <header names...>]
#                           [EXPORT <export set>])
# Installs <target> into the export set (warmstartTargets unless EXPORT names another, as the
# PETSc plugin's component does) and the .h files under <folder> into include/ (the folder holds
# <prefix>/<name>.h, e.g. include/rod/rod_model.h).
function(warmstart_install_library target)
  cmake_parse_arguments(ARG "" "HEADERS;EXPORT" "EXCLUDE" ${ARGN})
  if(NOT ARG_EXPORT)
    set(ARG_EXPORT warmstartTargets)
  endif()
  if(NOT ARG_HEADERS)
    message(FATAL_ERROR "warmstart_install_library(${target}): HEADERS <folder> is missing")
  endif()
  # The public headers use C++20; users compiling with an older default get it from the target.
  target_compile_features(${target} PUBLIC cxx_std_20)
  install(TARGETS ${target} EXPORT ${ARG_EXPORT}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  set(excludes "")
  foreach(name ${ARG_EXCLUDE})
    list(APPEND excludes PATTERN ${name} EXCLUDE)
  endforeach()
  install(DIRECTORY ${ARG_HEADERS}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          FILES_MATCHING PATTERN "*.h" ${excludes})
  set_property(GLOBAL APPEND PROPERTY WARMSTART_INSTALLED_TARGETS ${target})
endfunction()

# warmstart_install_package(): the generated header, warmstart::codegen, the export set and
# warmstartConfig.cmake with what the exported targets need found first.
function(warmstart_install_package)
  install(FILES ${WARMSTART_GENERATED_INCLUDE_DIR}/warmstart/config.h
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/warmstart)
  set_target_properties(warmstart_codegen PROPERTIES EXPORT_NAME codegen)
  install(TARGETS warmstart_codegen EXPORT warmstartTargets)
  install(EXPORT warmstartTargets NAMESPACE warmstart:: DESTINATION ${WARMSTART_INSTALL_CMAKEDIR})

  # Dependencies of the exported targets, PRIVATE ones included: the libraries are static, so
  # their users link Cholmod::cholmod and Threads::Threads too.
  get_property(installed GLOBAL PROPERTY WARMSTART_INSTALLED_TARGETS)
  set(WARMSTART_FIND_DEPENDENCIES "find_dependency(Eigen3 3.4 NO_MODULE)\nfind_dependency(Cholmod)")
  if(gnn IN_LIST installed)
    string(APPEND WARMSTART_FIND_DEPENDENCIES
           "\nfind_dependency(nlohmann_json 3)\nfind_dependency(Threads)")
  endif()
  if(warmstart_ceres IN_LIST installed)
    string(APPEND WARMSTART_FIND_DEPENDENCIES "\nfind_dependency(Ceres)\n"
           "include(\"\${CMAKE_CURRENT_LIST_DIR}/WarmstartCeres.cmake\")")
  endif()
  # The PETSc plugin is the component "petsc" with an export set of its own
  # (warmstartPetscTargets): only find_package(warmstart COMPONENTS petsc) looks for PETSc and MPI,
  # so the users of the other libraries need neither (nor pkg-config), as the build does not.
  set(WARMSTART_PETSC_COMPONENT_BUILT FALSE)
  set(WARMSTART_PETSC_BUILT_VERSION "")
  set(petsc_files "")
  if(warmstart_petsc IN_LIST installed)
    install(EXPORT warmstartPetscTargets NAMESPACE warmstart::
            DESTINATION ${WARMSTART_INSTALL_CMAKEDIR})
    set(WARMSTART_PETSC_COMPONENT_BUILT TRUE)
    set(WARMSTART_PETSC_BUILT_VERSION ${PETSC_VERSION})
    set(petsc_files ${PROJECT_SOURCE_DIR}/cmake/WarmstartPetscLibrary.cmake)
    list(REMOVE_ITEM installed warmstart_petsc)
  endif()
  string(REPLACE ";" " " WARMSTART_INSTALLED_TARGETS_TEXT "${installed}")
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/warmstartConfig.cmake.in
                                ${PROJECT_BINARY_DIR}/warmstartConfig.cmake
                                INSTALL_DESTINATION ${WARMSTART_INSTALL_CMAKEDIR})
  # 0.x: a new minor version may change the API.
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/warmstartConfigVersion.cmake
                                   COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/warmstartConfig.cmake
                ${PROJECT_BINARY_DIR}/warmstartConfigVersion.cmake
                ${PROJECT_SOURCE_DIR}/cmake/FindCholmod.cmake
                ${PROJECT_SOURCE_DIR}/cmake/WarmstartCeres.cmake ${petsc_files}
          DESTINATION ${WARMSTART_INSTALL_CMAKEDIR})
  message(STATUS "Installed and exported as warmstart::<name>: ${WARMSTART_INSTALLED_TARGETS_TEXT}")
  if(WARMSTART_PETSC_COMPONENT_BUILT)
    message(STATUS "Installed and exported as the component petsc: warmstart::warmstart_petsc")
  else()
    message(STATUS "Not in the package: warmstart::warmstart_petsc (the PETSc plugin is not built)")
  endif()
endfunction()
