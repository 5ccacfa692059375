# The layering check (run by ctest as LayeringIsOneDirectional): a library may include only the
# layers below it (docs/architecture.md).
#   warmstart knows no network, no physics and no adapter; gnn knows no solver, no physics;
#   the bridge knows no adapter; only warmstart/ceres and adapters/rod/ceres see Ceres headers;
#   adapters never include each other (an adapter's headers are include/<name>/ in its folder);
#   inside the rod adapter each stage includes only the stages below it:
#     model < solve < {contacts, learning < data}, model < ceres, and scene (the top) sees all;
#     model, solve, contacts and ceres include nothing of gnn or the bridge (learning is above
#     solve); likewise the springs adapter outside its learning folder;
#   the PETSc plugin (petsc/) sees warmstart only, and warmstart, gnn and the bridge see no PETSc;
#   in the rod adapter only its petsc stage (above learning) sees the plugin and PETSc.
# Usage: cmake -DSOURCE_DIR=<repo> -P CheckLayering.cmake
set(violations "")

function(check_file file forbidden_prefixes allowed_rod_headers)
  file(STRINGS "${file}" includes REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]")
  foreach(line ${includes})
    foreach(bad ${forbidden_prefixes})
      if(line MATCHES "[<\"]${bad}")
        set(violations "${violations}\n${file}: ${line}")
      endif()
    endforeach()
    if(NOT "${allowed_rod_headers}" STREQUAL "ANY" AND line MATCHES "[<\"]rod/([a-z_0-9]+\\.h)")
      list(FIND allowed_rod_headers "${CMAKE_MATCH_1}" found)
      if(found EQUAL -1)
        set(violations "${violations}\n${file}: ${line} (a stage above this one)")
      endif()
    endif()
  endforeach()
  set(violations "${violations}" PARENT_SCOPE)
endfunction()

function(check_tree root forbidden_prefixes allowed_rod_headers)
  file(GLOB_RECURSE files "${root}/*.h" "${root}/*.cc")
  foreach(f ${files})
    check_file("${f}" "${forbidden_prefixes}" "${allowed_rod_headers}")
  endforeach()
  set(violations "${violations}" PARENT_SCOPE)
endfunction()

# The adapters and the include folders of their headers (adapters/<name>/**/include/<folder>/).
file(GLOB adapter_dirs LIST_DIRECTORIES true "${SOURCE_DIR}/adapters/*")
set(adapter_names "")
foreach(dir ${adapter_dirs})
  if(IS_DIRECTORY "${dir}")
    get_filename_component(name "${dir}" NAME)
    list(APPEND adapter_names ${name})
    file(GLOB_RECURSE headers "${dir}/*.h")
    set(folders_${name} "")
    foreach(header ${headers})
      if(header MATCHES "/include/([a-z_0-9]+)/[^/]+\\.h$")
        list(APPEND folders_${name} "${CMAKE_MATCH_1}/")
      endif()
    endforeach()
    list(REMOVE_DUPLICATES folders_${name})
  endif()
endforeach()
set(all_adapter_folders "")
foreach(name ${adapter_names})
  list(APPEND all_adapter_folders ${folders_${name}})
endforeach()

# The generic layers.
check_tree("${SOURCE_DIR}/warmstart" "gnn/;bridge/;${all_adapter_folders}" ANY)
file(GLOB_RECURSE plain_warmstart "${SOURCE_DIR}/warmstart/include/*" "${SOURCE_DIR}/warmstart/src/*")
foreach(f ${plain_warmstart})
  check_file("${f}" "ceres/" ANY)
endforeach()
check_tree("${SOURCE_DIR}/gnn" "warmstart/;bridge/;ceres/;${all_adapter_folders}" ANY)
check_tree("${SOURCE_DIR}/bridge" "ceres/;${all_adapter_folders}" ANY)

# The PETSc plugin (petsc/) is a box above warmstart: it sees warmstart and PETSc, nothing of the
# network, Ceres or an adapter; the generic layers below it include neither it nor PETSc.
if(IS_DIRECTORY "${SOURCE_DIR}/petsc")
  check_tree("${SOURCE_DIR}/petsc" "gnn/;bridge/;ceres/;${all_adapter_folders}" ANY)
endif()
foreach(tree warmstart gnn bridge)
  if(IS_DIRECTORY "${SOURCE_DIR}/${tree}")
    check_tree("${SOURCE_DIR}/${tree}" "warmstart_petsc/;petsc" ANY)
  endif()
endforeach()

# Adapters never include each other.
foreach(name ${adapter_names})
  set(others "")
  foreach(other ${adapter_names})
    if(NOT other STREQUAL name)
      foreach(folder ${folders_${other}})
        list(FIND folders_${name} "${folder}" own)
        if(own EQUAL -1)
          list(APPEND others "${folder}")
        endif()
      endforeach()
    endif()
  endforeach()
  if(others)
    check_tree("${SOURCE_DIR}/adapters/${name}" "${others}" ANY)
  endif()
endforeach()

# The springs step needs no network: only its learning folder (springs_learning) sees the bridge.
foreach(part include src)
  if(IS_DIRECTORY "${SOURCE_DIR}/adapters/springs/${part}")
    check_tree("${SOURCE_DIR}/adapters/springs/${part}" "bridge/;gnn/;ceres/" ANY)
  endif()
endforeach()

# The stages of the rod adapter.
set(rod_stages model solve contacts learning data ceres scene petsc)
set(below_model model)
set(below_solve model solve)
set(below_contacts model solve contacts)
set(below_learning model solve learning)
set(below_data model solve learning data)
set(below_ceres model ceres)
set(below_scene model solve contacts learning data ceres scene)
set(below_petsc model solve learning petsc)
set(generic_only_model "gnn/;bridge/;ceres/;warmstart_petsc/;petsc")
set(generic_only_solve "gnn/;bridge/;ceres/;warmstart_petsc/;petsc")
set(generic_only_contacts "gnn/;bridge/;ceres/;warmstart_petsc/;petsc")
set(generic_only_learning "ceres/;warmstart_petsc/;petsc")
set(generic_only_data "ceres/;warmstart_petsc/;petsc")
set(generic_only_ceres "gnn/;bridge/;warmstart_petsc/;petsc")
set(generic_only_scene "warmstart_petsc/;petsc")
set(generic_only_petsc "ceres/")
if(IS_DIRECTORY "${SOURCE_DIR}/adapters/rod/model")
  foreach(stage ${rod_stages})
    set(headers_${stage} "")
    file(GLOB stage_headers "${SOURCE_DIR}/adapters/rod/${stage}/include/rod/*.h")
    foreach(header ${stage_headers})
      get_filename_component(header_name "${header}" NAME)
      list(APPEND headers_${stage} "${header_name}")
    endforeach()
  endforeach()
  foreach(stage ${rod_stages})
    set(allowed "")
    foreach(lower ${below_${stage}})
      list(APPEND allowed ${headers_${lower}})
    endforeach()
    check_tree("${SOURCE_DIR}/adapters/rod/${stage}" "${generic_only_${stage}}" "${allowed}")
  endforeach()
endif()

if(violations)
  # Printed as it is (a fatal error's text is re-wrapped), then the failure.
  message(NOTICE "Layering violations (see docs/architecture.md):${violations}")
  message(FATAL_ERROR "the layering is not one-directional")
endif()
message(STATUS "Layering is one-directional")
