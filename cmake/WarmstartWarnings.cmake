# Warning and code-generation flags shared by every target of the project.
# WARMSTART_NATIVE compiles for the build machine's vector units (AVX2/AVX-512, FMA): the graph
# network is 2.6-3.1x slower with the SSE2 baseline, the rod step about 1.2x (docs/architecture.md,
# "Why native stays the default"). Turn it off to build binaries that run on other x86-64 machines.
option(WARMSTART_NATIVE "Compile with -march=native" ON)
option(WARMSTART_WERROR "Treat warnings as errors" OFF)

# Code generation: part of the libraries' ABI. With -march=native Eigen aligns to 64 bytes and uses
# its own aligned allocator, so code that links a library must be compiled the same way (freeing a
# library-allocated vector from code built without the flag crashes). Libraries therefore link
# warmstart_codegen PUBLIC, which hands the flag to their users.
add_library(warmstart_codegen INTERFACE)
if(WARMSTART_NATIVE)
  target_compile_options(warmstart_codegen INTERFACE -march=native)
endif()

# Warnings: private to each target.
add_library(warmstart_flags INTERFACE)
target_compile_options(warmstart_flags INTERFACE -Wall -Wextra -Wpedantic)
target_link_libraries(warmstart_flags INTERFACE warmstart_codegen)
if(WARMSTART_WERROR)
  target_compile_options(warmstart_flags INTERFACE -Werror)
endif()
# GCC 12 false positives, silenced only there: -Wmaybe-uninitialized inside Eigen's AVX-512 GEMM
# packing (the intrinsics' __Y temporaries) and -Wrestrict inside std::string (GCC bug 105651).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(warmstart_flags INTERFACE -Wno-maybe-uninitialized -Wno-restrict)
endif()
