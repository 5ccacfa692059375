# Defines warmstart::ceres_library, the Ceres that warmstart_ceres (and so rod_ceres) links.
# Included after find_package(Ceres) by warmstart/ceres/CMakeLists.txt and by the installed
# warmstartConfig.cmake, so the libraries and their users link the same Ceres.
#
# Debian's Ceres package config imports the static libceres.a, built for the SSE2 baseline. Its
# objects carry (hidden) copies of Eigen's inline functions; linked statically, the linker may
# pick one of those for our code, e.g. an aligned_malloc that aligns to 16 bytes where our
# -march=native code stores AVX-512 packets that need 64 (seen: a segmentation fault in
# Gauss-Seidel once the link order changed). The shared libceres.so keeps its copies to itself,
# so it is linked instead whenever it exists next to the static one.
if(TARGET warmstart::ceres_library)
  return()
endif()
get_target_property(ceres_static Ceres::ceres IMPORTED_LOCATION_RELEASE)
if(NOT ceres_static)
  get_target_property(ceres_static Ceres::ceres IMPORTED_LOCATION)
endif()
get_filename_component(ceres_dir "${ceres_static}" DIRECTORY)
find_library(CERES_SHARED_LIBRARY NAMES libceres.so PATHS "${ceres_dir}" NO_DEFAULT_PATH)
mark_as_advanced(CERES_SHARED_LIBRARY)
if(CERES_SHARED_LIBRARY)
  add_library(warmstart::ceres_library SHARED IMPORTED)
  set_target_properties(warmstart::ceres_library PROPERTIES
                        IMPORTED_LOCATION "${CERES_SHARED_LIBRARY}")
  foreach(property INTERFACE_INCLUDE_DIRECTORIES INTERFACE_COMPILE_DEFINITIONS
                   INTERFACE_COMPILE_FEATURES)
    get_target_property(value Ceres::ceres ${property})
    if(value)
      set_target_properties(warmstart::ceres_library PROPERTIES ${property} "${value}")
    endif()
  endforeach()
  # Ceres's public headers use glog (and its flags).
  get_target_property(ceres_interface Ceres::ceres INTERFACE_LINK_LIBRARIES)
  foreach(item ${ceres_interface})
    if(item MATCHES "glog|gflags")
      set_property(TARGET warmstart::ceres_library APPEND PROPERTY INTERFACE_LINK_LIBRARIES ${item})
    endif()
  endforeach()
else()
  message(WARNING "libceres.so not found next to ${ceres_static}: linking the static Ceres, whose "
                  "copies of Eigen's inline functions may not match -march=native code")
  add_library(warmstart::ceres_library INTERFACE IMPORTED)
  set_target_properties(warmstart::ceres_library PROPERTIES INTERFACE_LINK_LIBRARIES Ceres::ceres)
endif()
