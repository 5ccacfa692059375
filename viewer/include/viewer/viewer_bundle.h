// The viewer's script (viewer/src with three.js, bundled by esbuild at build time) as a string,
// so that rodsim writes pages that need no file and no network at run time.
#pragma once

#include <string>

namespace viewer {

/// The minified script that goes between <script> and </script> of a viewer page (checked at
/// build time to contain no "</script"). About 0.6 MB.
std::string ViewerScript();

}  // namespace viewer
