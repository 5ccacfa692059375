# The browser viewer (docs/viewer.md): viewer/src with three.js, bundled by esbuild (viewer/build.mjs)
# into a C++ source, so that rodsim writes self-contained pages. Needs node and the npm packages of
# package-lock.json, which scripts/install_deps.sh installs (npm ci); nothing is downloaded here.
# Without them the viewer is left out with the reason: rodsim view and --view say it, and the
# viewer tests are skipped with it.
find_program(WARMSTART_NODE NAMES node nodejs)
set(viewer_reason "")
if(NOT WARMSTART_NODE)
  set(viewer_reason "node was not found (scripts/install_deps.sh installs Debian's nodejs and npm)")
elseif(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/esbuild/package.json
       OR NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/three/package.json)
  set(viewer_reason "viewer/node_modules is missing (scripts/install_deps.sh runs npm ci in viewer/)")
endif()
set_property(GLOBAL PROPERTY WARMSTART_VIEWER_MISSING_REASON "${viewer_reason}")
# Configure again when node_modules appears or goes (the folder's time stamp changes then).
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR})
if(viewer_reason)
  message(WARNING "viewer: not built: ${viewer_reason}. rodsim view and simulate --view will say "
                  "so, and the viewer tests are skipped.")
  return()
endif()
message(STATUS "viewer: bundling with ${WARMSTART_NODE}")

file(GLOB viewer_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*)
set(bundle_cc ${CMAKE_CURRENT_BINARY_DIR}/viewer_bundle.cc)
set(bundle_js ${CMAKE_CURRENT_BINARY_DIR}/viewer_bundle.js)
add_custom_command(
  OUTPUT ${bundle_cc} ${bundle_js}
  COMMAND ${WARMSTART_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs ${bundle_cc} ${bundle_js}
  DEPENDS ${viewer_sources} ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs
          ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "Bundling the viewer (esbuild, three.js)"
  VERBATIM)
add_library(viewer_bundle STATIC ${bundle_cc})
target_include_directories(viewer_bundle PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
