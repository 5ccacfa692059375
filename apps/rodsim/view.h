// `rodsim view`: turns trajectories (and their summaries) into one self-contained HTML page that
// plays them in 3D in a browser, offline; also the entry `simulate --view` calls with the run it
// has in memory. Every input is checked before anything is written.
//
// Design note. The page is the bundled viewer script (viewer/, three.js, embedded at build time)
// plus the data: a JSON header ("ws-meta": rods, ground, frame times, contacts, the summaries,
// the differences between runs) and the positions and orientations as base64 binary, frame by
// frame, either float32 or quantised (positions to 16 bits per axis over the trajectories'
// bounding box, orientations to 32 bits, "smallest three" quaternions), so that large runs stay
// a few bytes per segment and frame. The header and the script come first and the frames follow
// in chunks of a few frames, in frame order: the browser runs the viewer as soon as it has parsed
// the script and shows the first frame while it is still parsing a large page (parsing the base64
// text, about 30 MB/s, is what a large page's load time is made of); a chunk is decoded when a
// frame in it is first shown. Differences between side-by-side runs are computed here in double
// precision, before any quantisation.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace rodsim {

extern const char* const kViewUsage;

/// `rodsim view --trajectory T[,T2...] [--summary S[,S2...]] --out PAGE.html ...` (kViewUsage).
/// Returns 0 after writing the page; throws UsageError naming the file and the problem (exit 1,
/// no page written) on bad input or when this rodsim was built without the viewer.
int View(int argc, char** argv);

/// How positions and orientations go into the page.
enum class ViewPrecision {
  kQuantised,  ///< positions 3 x uint16 over the bounding box, orientations 32 bits: 10 bytes
  kFloat32,    ///< positions 3 x float32, orientations 4 x float32: 28 bytes
};

/// One run shown in the page. The JSON is not owned (trajectories can be gigabytes) and must
/// outlive the call.
struct ViewRun {
  const nlohmann::json* trajectory = nullptr;  ///< as written by `simulate --trajectory`
  const nlohmann::json* summary = nullptr;     ///< as written by `simulate --summary`, or null
  std::string label;                  ///< shown in the page; empty: derived from the sources
  std::string trajectory_source;      ///< file name used in messages
  std::string summary_source;         ///< file name used in messages
};

struct ViewOptions {
  int frame_every = 1;  ///< keep every k-th frame (and always the first and the last), k >= 1
  ViewPrecision precision = ViewPrecision::kQuantised;
  std::string title;    ///< empty: the summary's scene or the trajectory's file name
};

/// Checks every run (keys, types, counts against "rods", summary steps against the frames) and
/// that all runs are of one scene (rods, ground, time step, frame times, initial state), then
/// writes the page at `path` through a temporary file and a rename. Throws UsageError naming
/// the file and the problem; `path` is untouched then. Returns the page's size in bytes.
size_t WriteViewPage(const std::vector<ViewRun>& runs, const ViewOptions& options,
                     const std::string& path);

/// For `simulate --view PATH`: throws UsageError (before the run) if this rodsim has no viewer.
void RequireViewer(const std::string& flag);

/// For `simulate --view PATH`: writes the page of the run just simulated and prints its path.
void WriteSimulationView(const std::string& path, const nlohmann::json& trajectory,
                         const nlohmann::json& summary, const std::string& scene_source);

}  // namespace rodsim
