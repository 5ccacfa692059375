# warmstart_ceres: nonlinear least squares over Ceres. The only target that sees Ceres headers
# (they are slow to compile and large), so the rest of the library builds without them.
find_package(Ceres REQUIRED)
# Debian's Ceres package config imports the static libceres.a, built for the SSE2 baseline. Its
# objects carry (hidden) copies of Eigen's inline functions; linked statically, the linker may
# pick one of those for our code, e.g. an aligned_malloc that aligns to 16 bytes where our
# -march=native code stores AVX-512 packets that need 64 (seen: a segmentation fault in
# Gauss-Seidel once the link order changed). The shared libceres.so keeps its copies to itself,
# so it is linked instead whenever it exists next to the static one.
get_target_property(ceres_static Ceres::ceres IMPORTED_LOCATION_RELEASE)
if(NOT ceres_static)
  get_target_property(ceres_static Ceres::ceres IMPORTED_LOCATION)
endif()
get_filename_component(ceres_dir "${ceres_static}" DIRECTORY)
find_library(CERES_SHARED_LIBRARY NAMES libceres.so PATHS "${ceres_dir}" NO_DEFAULT_PATH)
if(CERES_SHARED_LIBRARY)
  add_library(warmstart_ceres_library SHARED IMPORTED)
  set_target_properties(warmstart_ceres_library PROPERTIES IMPORTED_LOCATION "${CERES_SHARED_LIBRARY}")
  foreach(property INTERFACE_INCLUDE_DIRECTORIES INTERFACE_COMPILE_DEFINITIONS
                   INTERFACE_COMPILE_FEATURES)
    get_target_property(value Ceres::ceres ${property})
    if(value)
      set_target_properties(warmstart_ceres_library PROPERTIES ${property} "${value}")
    endif()
  endforeach()
  # Ceres's public headers use glog (and its flags).
  get_target_property(ceres_interface Ceres::ceres INTERFACE_LINK_LIBRARIES)
  foreach(item ${ceres_interface})
    if(item MATCHES "glog|gflags")
      target_link_libraries(warmstart_ceres_library INTERFACE ${item})
    endif()
  endforeach()
  set(ceres_target warmstart_ceres_library)
else()
  message(WARNING "libceres.so not found next to ${ceres_static}: linking the static Ceres, whose "
                  "copies of Eigen's inline functions may not match -march=native code")
  set(ceres_target Ceres::ceres)
endif()
add_library(warmstart_ceres src/nonlinear_least_squares.cc)
target_include_directories(warmstart_ceres PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(warmstart_ceres PUBLIC warmstart ${ceres_target} PRIVATE warmstart_flags)
