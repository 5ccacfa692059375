// Static pictures of rods over time: the centre lines at a few instants projected onto a chosen
// coordinate plane, as an SVG that explains itself (title, axes with ticks in metres, the
// ground line, a colour bar for time, a legend) or as a PNG of the same drawing without text.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace rodsim {

/// One drawn instant: the polyline through the joint points of every rod.
struct PlotFrame {
  double time = 0;  ///< s
  std::vector<std::vector<Eigen::Vector3d>> rods;
};

/// The projection plane: the first axis is drawn to the right, the second up.
enum class PlotPlane { kXY, kXZ, kYZ };

/// "xy", "xz" or "yz"; false (and `plane` untouched) for anything else.
bool ParsePlotPlane(const std::string& text, PlotPlane* plane);

struct SideViewOptions {
  std::string title;  ///< e.g. the scene file's name; the plane and times are added below it
  PlotPlane plane = PlotPlane::kXY;
  bool has_ground = false;
  double ground_height = 0;                                 ///< m, along the normal
  Eigen::Vector3d ground_normal = Eigen::Vector3d::UnitY();  ///< unit
};

/// The frames (coloured by time) as an SVG document, 900 x 620, equal axis scaling. The ground
/// is drawn as a line where the plane sees it edge-on (its normal within ~6 degrees of the
/// picture plane); otherwise the legend says that it faces the viewer.
std::string RenderSideViewSvg(const std::vector<PlotFrame>& frames, const SideViewOptions& options);

/// The same drawing as a PNG file's bytes (900 x 620 RGB, no text; uncompressed deflate blocks,
/// so no zlib is needed).
std::string RenderSideViewPng(const std::vector<PlotFrame>& frames, const SideViewOptions& options);

}  // namespace rodsim
