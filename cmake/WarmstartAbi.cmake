# The code-generation ABI of the libraries, recorded for the guard in warmstart/types.h.
# Eigen's heap alignment (EIGEN_MAX_ALIGN_BYTES) and vector width follow the instruction-set flags
# (warmstart_codegen, cmake/WarmstartWarnings.cmake), and every Eigen object that crosses into the
# libraries carries them. A probe compiled with those flags at configure time reads them off Eigen
# itself; warmstart/config.h (generated from warmstart/include/warmstart/config.h.in, installed
# with the headers) records them, so code compiled with other flags fails to compile instead of
# crashing with "double free or corruption".
# Sets WARMSTART_GENERATED_INCLUDE_DIR (the build tree's folder of generated public headers).
get_target_property(codegen_flags warmstart_codegen INTERFACE_COMPILE_OPTIONS)
if(NOT codegen_flags)
  set(codegen_flags "")
endif()
set(WARMSTART_GENERATED_INCLUDE_DIR ${PROJECT_BINARY_DIR}/generated/include)

# The probe runs once per compiler, flags, Eigen and probe source; later configures reuse the
# cached answer.
get_target_property(eigen_include_dirs Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
file(SHA256 ${CMAKE_CURRENT_LIST_DIR}/warmstart_abi_probe.cc probe_hash)
set(probe_key "${CMAKE_CXX_COMPILER};${codegen_flags};${eigen_include_dirs};${probe_hash}")
if(NOT "${probe_key}" STREQUAL "${WARMSTART_ABI_PROBE_KEY}")
  set(probe_binary ${PROJECT_BINARY_DIR}/CMakeFiles/warmstart_abi_probe.bin)
  try_compile(probe_compiled ${PROJECT_BINARY_DIR}/CMakeFiles/warmstart_abi_probe
              SOURCES ${CMAKE_CURRENT_LIST_DIR}/warmstart_abi_probe.cc
              COMPILE_DEFINITIONS ${codegen_flags}
              LINK_LIBRARIES Eigen3::Eigen
              CXX_STANDARD 20
              OUTPUT_VARIABLE probe_log
              COPY_FILE ${probe_binary})
  if(NOT probe_compiled)
    message(FATAL_ERROR "The Eigen ABI probe (cmake/warmstart_abi_probe.cc) did not compile with "
                        "the flags '${codegen_flags}':\n${probe_log}")
  endif()
  file(STRINGS ${probe_binary} probe_strings REGEX "^warmstart_abi_")
  set(align "")
  set(packet "")
  set(isa "")
  foreach(line ${probe_strings})
    if(line MATCHES "^warmstart_abi_align=([0-9]+)$")
      set(align ${CMAKE_MATCH_1})
    elseif(line MATCHES "^warmstart_abi_packet=([0-9])$")
      set(packet ${CMAKE_MATCH_1})
    elseif(line MATCHES "^warmstart_abi_isa= (.*)$")
      set(isa "${CMAKE_MATCH_1}")
    endif()
  endforeach()
  if(align STREQUAL "" OR packet STREQUAL "" OR isa STREQUAL "")
    message(FATAL_ERROR "The Eigen ABI probe's strings were not found in ${probe_binary} "
                        "(found: '${probe_strings}')")
  endif()
  set(WARMSTART_EIGEN_MAX_ALIGN_BYTES ${align} CACHE INTERNAL "Eigen's alignment in the libraries")
  set(WARMSTART_EIGEN_DOUBLE_PACKET_SIZE ${packet} CACHE INTERNAL "Doubles per Eigen packet")
  set(WARMSTART_EIGEN_INSTRUCTION_SETS "${isa}" CACHE INTERNAL "Eigen's instruction sets")
  set(WARMSTART_ABI_PROBE_KEY "${probe_key}" CACHE INTERNAL "What the ABI probe was run with")
endif()

string(JOIN " " WARMSTART_CODEGEN_FLAGS_TEXT ${codegen_flags})
if(WARMSTART_CODEGEN_FLAGS_TEXT STREQUAL "")
  set(WARMSTART_CODEGEN_FLAGS_TEXT "none (the compiler's default instruction sets)")
endif()
message(STATUS "Eigen ABI of the libraries: "
               "EIGEN_MAX_ALIGN_BYTES=${WARMSTART_EIGEN_MAX_ALIGN_BYTES}, "
               "${WARMSTART_EIGEN_DOUBLE_PACKET_SIZE} doubles per packet "
               "(${WARMSTART_EIGEN_INSTRUCTION_SETS}; flags: ${WARMSTART_CODEGEN_FLAGS_TEXT})")
configure_file(${PROJECT_SOURCE_DIR}/warmstart/include/warmstart/config.h.in
               ${WARMSTART_GENERATED_INCLUDE_DIR}/warmstart/config.h @ONLY)
