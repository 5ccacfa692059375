// A side view of rods over time (x horizontal, y up, like the paper's Figure 8) as SVG or PNG.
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

/// Writes the frames (drawn light to dark with time) into an SVG document string. The view is
/// the x-y plane, scaled to fit with equal axes.
std::string RenderSideViewSvg(const std::vector<PlotFrame>& frames, const std::string& title);

/// The same picture as a PNG file's bytes (800 x 600 RGB, no text; uncompressed deflate blocks,
/// so no zlib is needed).
std::string RenderSideViewPng(const std::vector<PlotFrame>& frames);

}  // namespace rodsim
