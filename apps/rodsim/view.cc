// `rodsim view`: checks trajectories and summaries, encodes the frames compactly and writes the
// self-contained viewer page (view.h has the design note, docs/viewer.md the page's format).
#include "view.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "cli.h"

#if WARMSTART_HAVE_VIEWER
#include "viewer/viewer_bundle.h"
#endif

namespace rodsim {

const char* const kViewUsage = R"(usage: rodsim view --trajectory T.json[,T2.json...] --out PAGE.html [options]

Writes one self-contained HTML page (works offline from file://) that plays the runs in 3D:
rods as tubes with a twist stripe, the ground, contacts and fixed segments, colouring by rod,
stretch, curvature or speed, and the summaries' per-step charts. Several runs of one scene are
shown side by side with the same camera and clock and their difference in positions.

options:
  --trajectory FILES  comma-separated trajectory JSON files (simulate --trajectory), one per run
  --summary FILES     their summaries (simulate --summary) in the same order (optional)
  --labels NAMES      comma-separated run labels (default: warm start and solver of the
                      summary, else the file name)
  --out PAGE.html     the page to write (required)
  --frame-every K     keep every K-th frame and the last, K >= 1 (default 1)
  --precision P       quantised (default; 10 bytes per segment and frame, positions to 1/65535
                      of the bounding box) | float32 (28 bytes)
  --title TEXT        page title (default: the summary's scene, else the trajectory's file name)

Exit status: 0 when the page is written, 1 on bad input (a message names the file and the
problem; no page is written).
)";

namespace {

using Json = nlohmann::json;

// Frame times are sums of the time step, so they are multiples of it up to rounding; this
// relative slack (in units of the time step) absorbs 1e5 steps of accumulated rounding.
constexpr double kTimeTolerance = 1e-6;
// Runs of one scene start from the same state, written with 17 significant digits: their
// initial positions agree to rounding; more than this (m) means another scene.
constexpr double kSameInitialStateTolerance = 1e-9;
// Radii, lengths and ground values of one scene agree to rounding (relative).
constexpr double kSameSceneRelativeTolerance = 1e-12;
// Raw bytes of frames per base64 <script> chunk, at most: small enough that decoding one chunk
// when playback reaches it takes milliseconds and that the page shows its first frames long
// before a large page is parsed; a frame larger than this is a chunk of its own.
constexpr size_t kChunkBytes = 1u << 20;
// Frames per chunk, at most, so that even small pages have several chunks and the chunked
// decoding is exercised by the tests' pages.
constexpr size_t kMaxFramesPerChunk = 16;

struct RodInfo {
  int segments = 0;
  int first_segment = 0;
  double radius = 0;  // m
  double length = 0;  // m
  std::vector<int> fixed_segments;
};

struct Ground {
  double height = 0;                 // m
  std::array<double, 3> normal{};  // unit
};

// One run after checking: frame-major arrays, frames from the first non-finite one dropped.
struct CheckedRun {
  std::string source;          // the trajectory file, for messages
  std::string summary_source;  // the summary file, for messages
  std::string label;
  double time_step = 0;  // s
  std::vector<RodInfo> rods;
  int num_segments = 0;
  bool has_ground = false;
  Ground ground;
  std::vector<double> times;         // s, one per kept frame
  std::vector<double> positions;     // m, [frame][segment][x, y, z]
  std::vector<double> orientations;  // [frame][segment][w, x, y, z]
  bool has_contacts = false;
  std::vector<std::vector<int>> contacts;  // per frame: a0, b0, a1, b1, ... (b = -1: ground)
  double non_finite_from = -1;  // s; time of the first frame left out as non-finite, -1 if none
  double recorded_end_time = 0;  // s; time of the last frame in the file, finite or not
  Json summary = nullptr;
};

[[noreturn]] void Fail(const std::string& source, const std::string& what) {
  throw UsageError(source + ": " + what);
}

std::string TypeName(const Json& value) { return value.type_name(); }

const Json& Member(const Json& object, const std::string& key, const std::string& path,
                   const std::string& source) {
  if (!object.is_object()) Fail(source, path + " must be an object, got " + TypeName(object));
  auto it = object.find(key);
  if (it == object.end()) {
    Fail(source, "has no key '" + (path.empty() ? key : path + "." + key) + "'");
  }
  return *it;
}

double Number(const Json& value, const std::string& path, const std::string& source) {
  if (!value.is_number()) Fail(source, path + " must be a number, got " + TypeName(value));
  return value.get<double>();
}

int Integer(const Json& value, const std::string& path, const std::string& source, long long min,
            long long max) {
  if (!value.is_number_integer()) {
    Fail(source, path + " must be an integer, got " + TypeName(value) +
                     (value.is_number() ? " " + value.dump() : ""));
  }
  const long long v = value.get<long long>();
  if (v < min || v > max) {
    Fail(source, path + " = " + std::to_string(v) + " is not in [" + std::to_string(min) + ", " +
                     std::to_string(max) + "]");
  }
  return static_cast<int>(v);
}

const Json& Array(const Json& value, const std::string& path, const std::string& source) {
  if (!value.is_array()) Fail(source, path + " must be an array, got " + TypeName(value));
  return value;
}

// A vector of `size` numbers; null entries (how JSON writes NaN) become NaN.
void ReadVector(const Json& value, size_t size, const std::string& path, const std::string& source,
                double* out) {
  if (!value.is_array() || value.size() != size) {
    Fail(source, path + " must be an array of " + std::to_string(size) + " numbers, got " +
                     (value.is_array() ? std::to_string(value.size()) + " entries" : TypeName(value)));
  }
  for (size_t i = 0; i < size; ++i) {
    const Json& x = value[i];
    if (x.is_number()) {
      out[i] = x.get<double>();
    } else if (x.is_null()) {
      out[i] = std::numeric_limits<double>::quiet_NaN();
    } else {
      Fail(source, path + "[" + std::to_string(i) + "] must be a number, got " + TypeName(x));
    }
  }
}

std::string Index(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

// Per-frame arrays of the rods' segments (positions: 3 values, orientations: 4).
void ReadPerSegment(const Json& frame, const char* key, int width, const std::vector<RodInfo>& rods,
                    const std::string& frame_path, const std::string& source, double* out) {
  const std::string path = frame_path + "." + key;
  const Json& per_rod = Array(Member(frame, key, frame_path, source), path, source);
  if (per_rod.size() != rods.size()) {
    Fail(source, path + " has " + std::to_string(per_rod.size()) + " rods, \"rods\" has " +
                     std::to_string(rods.size()));
  }
  for (size_t r = 0; r < rods.size(); ++r) {
    const std::string rod_path = Index(path, r);
    const Json& segments = Array(per_rod[r], rod_path, source);
    if (segments.size() != static_cast<size_t>(rods[r].segments)) {
      Fail(source, rod_path + " has " + std::to_string(segments.size()) + " entries, rods[" +
                       std::to_string(r) + "].segments = " + std::to_string(rods[r].segments));
    }
    for (int s = 0; s < rods[r].segments; ++s) {
      ReadVector(segments[s], width, Index(rod_path, s), source,
                 out + static_cast<size_t>(width) * (rods[r].first_segment + s));
    }
  }
}

bool AllFinite(const double* begin, const double* end) {
  return std::all_of(begin, end, [](double x) { return std::isfinite(x); });
}

CheckedRun CheckTrajectory(const Json& trajectory, const std::string& source) {
  CheckedRun run;
  run.source = source;
  if (!trajectory.is_object()) Fail(source, "a trajectory must be a JSON object, got " + TypeName(trajectory));
  run.time_step = Number(Member(trajectory, "time_step", "", source), "time_step", source);
  if (!(run.time_step > 0) || !std::isfinite(run.time_step)) {
    Fail(source, "time_step must be > 0, got " + std::to_string(run.time_step));
  }
  const Json& rods = Array(Member(trajectory, "rods", "", source), "rods", source);
  if (rods.empty()) Fail(source, "\"rods\" is empty");
  for (size_t r = 0; r < rods.size(); ++r) {
    const std::string path = Index("rods", r);
    RodInfo rod;
    rod.segments = Integer(Member(rods[r], "segments", path, source), path + ".segments", source, 1,
                           100'000'000);
    rod.first_segment = Integer(Member(rods[r], "first_segment", path, source),
                                path + ".first_segment", source, 0, 2'000'000'000);
    if (rod.first_segment != run.num_segments) {
      Fail(source, path + ".first_segment = " + std::to_string(rod.first_segment) +
                       ", expected " + std::to_string(run.num_segments) +
                       " (the segments of the rods before it)");
    }
    rod.radius = Number(Member(rods[r], "radius", path, source), path + ".radius", source);
    rod.length = Number(Member(rods[r], "length", path, source), path + ".length", source);
    if (!(rod.radius > 0) || !(rod.length > 0)) Fail(source, path + ": radius and length must be > 0");
    if (auto it = rods[r].find("fixed_segments"); it != rods[r].end()) {
      const Json& fixed = Array(*it, path + ".fixed_segments", source);
      for (size_t i = 0; i < fixed.size(); ++i) {
        rod.fixed_segments.push_back(Integer(fixed[i], Index(path + ".fixed_segments", i), source, 0,
                                             rod.segments - 1));
      }
    }
    run.num_segments += rod.segments;
    run.rods.push_back(std::move(rod));
  }
  if (auto it = trajectory.find("ground"); it != trajectory.end() && !it->is_null()) {
    run.has_ground = true;
    run.ground.height = Number(Member(*it, "height", "ground", source), "ground.height", source);
    ReadVector(Member(*it, "normal", "ground", source), 3, "ground.normal", source,
               run.ground.normal.data());
    const double norm = std::hypot(run.ground.normal[0], run.ground.normal[1], run.ground.normal[2]);
    if (!(norm > 0) || !std::isfinite(norm)) Fail(source, "ground.normal must be a non-zero vector");
    for (double& n : run.ground.normal) n /= norm;
  }
  const Json& frames = Array(Member(trajectory, "frames", "", source), "frames", source);
  if (frames.empty()) Fail(source, "\"frames\" is empty");
  const size_t num_segments = run.num_segments;
  run.positions.resize(frames.size() * num_segments * 3);
  run.orientations.resize(frames.size() * num_segments * 4);
  size_t num_kept = frames.size();
  for (size_t f = 0; f < frames.size(); ++f) {
    const std::string path = Index("frames", f);
    const double time = Number(Member(frames[f], "time", path, source), path + ".time", source);
    const double steps = time / run.time_step;
    if (!std::isfinite(time) || std::abs(steps - std::round(steps)) > kTimeTolerance) {
      Fail(source, path + ".time = " + std::to_string(time) + " is not a multiple of time_step " +
                       std::to_string(run.time_step));
    }
    if (!run.times.empty() && !(time > run.times.back())) {
      Fail(source, path + ".time = " + std::to_string(time) + " does not increase");
    }
    run.times.push_back(time);
    double* positions = run.positions.data() + f * num_segments * 3;
    double* orientations = run.orientations.data() + f * num_segments * 4;
    ReadPerSegment(frames[f], "positions", 3, run.rods, path, source, positions);
    ReadPerSegment(frames[f], "orientations", 4, run.rods, path, source, orientations);
    std::vector<int> contacts;
    if (auto it = frames[f].find("contacts"); it != frames[f].end()) {
      run.has_contacts = true;
      const Json& list = Array(*it, path + ".contacts", source);
      for (size_t c = 0; c < list.size(); ++c) {
        const std::string contact_path = Index(path + ".contacts", c);
        if (!list[c].is_array() || list[c].size() != 2) {
          Fail(source, contact_path + " must be a pair [a, b] of segment indices");
        }
        contacts.push_back(Integer(list[c][0], contact_path + "[0]", source, 0, run.num_segments - 1));
        contacts.push_back(Integer(list[c][1], contact_path + "[1]", source, -1, run.num_segments - 1));
      }
    }
    run.contacts.push_back(std::move(contacts));
    const bool finite = AllFinite(positions, positions + num_segments * 3) &&
                        AllFinite(orientations, orientations + num_segments * 4);
    if (!finite && num_kept == frames.size()) num_kept = f;
  }
  run.recorded_end_time = run.times.back();
  if (num_kept == 0) Fail(source, "frames[0] is not finite");
  if (num_kept < frames.size()) {
    run.non_finite_from = run.times[num_kept];
    std::fprintf(stderr, "rodsim view: warning: %s: frames from t = %g s on are not finite and are "
                 "left out\n", source.c_str(), run.non_finite_from);
    run.times.resize(num_kept);
    run.contacts.resize(num_kept);
    run.positions.resize(num_kept * num_segments * 3);
    run.orientations.resize(num_kept * num_segments * 4);
  }
  return run;
}

// The summary must describe the same run: its time step, its segment count, and as many steps
// as the trajectory's last frame says, with every per-step series that long.
void CheckSummary(const Json& summary, const std::string& source, CheckedRun* run) {
  if (!summary.is_object()) Fail(source, "a summary must be a JSON object, got " + TypeName(summary));
  const int steps = Integer(Member(summary, "steps", "", source), "steps", source, 0, 2'000'000'000);
  if (auto it = summary.find("time_step"); it != summary.end()) {
    const double h = Number(*it, "time_step", source);
    if (std::abs(h - run->time_step) > kSameSceneRelativeTolerance * run->time_step) {
      Fail(source, "time_step = " + it->dump() + ", the trajectory " + run->source + " has " +
                       std::to_string(run->time_step));
    }
  }
  if (auto it = summary.find("num_segments"); it != summary.end()) {
    const int n = Integer(*it, "num_segments", source, 0, 2'000'000'000);
    if (n != run->num_segments) {
      Fail(source, "num_segments = " + std::to_string(n) + ", the trajectory " + run->source +
                       " has " + std::to_string(run->num_segments));
    }
  }
  const double recorded_steps = run->recorded_end_time / run->time_step;
  if (std::abs(recorded_steps - steps) > kTimeTolerance * std::max(1.0, recorded_steps)) {
    std::ostringstream what;
    what << "steps = " << steps << " (t = " << steps * run->time_step << " s), but the trajectory "
         << run->source << " ends at t = " << run->recorded_end_time << " s ("
         << std::lround(recorded_steps) << " steps): not the summary of this run";
    Fail(source, what.str());
  }
  const Json& series = Member(summary, "series", "", source);
  if (!series.is_object()) Fail(source, "series must be an object, got " + TypeName(series));
  for (const auto& [key, value] : series.items()) {
    auto check = [&](const Json& array, const std::string& path) {
      if (array.is_null()) return;
      if (!array.is_array()) Fail(source, path + " must be an array, got " + TypeName(array));
      if (array.size() != static_cast<size_t>(steps)) {
        Fail(source, path + " has " + std::to_string(array.size()) + " entries, steps = " +
                         std::to_string(steps));
      }
      for (size_t k = 0; k < array.size(); ++k) {
        if (!array[k].is_number() && !array[k].is_null()) {
          Fail(source, Index(path, k) + " must be a number, got " + TypeName(array[k]));
        }
      }
    };
    if (value.is_object()) {
      for (const auto& [stage, array] : value.items()) check(array, "series." + key + "." + stage);
    } else {
      check(value, "series." + key);
    }
  }
  run->summary = summary;
}

bool Near(double a, double b) {
  return std::abs(a - b) <= kSameSceneRelativeTolerance * std::max(std::abs(a), std::abs(b));
}

// Side by side needs runs of one scene: same rods, ground, time step, frame times (a run that
// became non-finite may stop early) and initial state.
void CheckSameScene(const CheckedRun& reference, const CheckedRun& run) {
  const std::string tail = " (" + reference.source + " has another): runs of different scenes "
                           "cannot be shown side by side";
  if (run.rods.size() != reference.rods.size()) {
    Fail(run.source, "has " + std::to_string(run.rods.size()) + " rods, " + reference.source +
                         " has " + std::to_string(reference.rods.size()) +
                         ": runs of different scenes cannot be shown side by side");
  }
  for (size_t r = 0; r < run.rods.size(); ++r) {
    const RodInfo &a = run.rods[r], &b = reference.rods[r];
    if (a.segments != b.segments) {
      Fail(run.source, Index("rods", r) + " has " + std::to_string(a.segments) + " segments, " +
                           reference.source + "'s has " + std::to_string(b.segments) +
                           ": runs of different scenes cannot be shown side by side");
    }
    if (!Near(a.radius, b.radius) || !Near(a.length, b.length) || a.fixed_segments != b.fixed_segments) {
      Fail(run.source, Index("rods", r) + ": radius, length or fixed segments differ" + tail);
    }
  }
  if (run.has_ground != reference.has_ground ||
      (run.has_ground && (!Near(run.ground.height, reference.ground.height) ||
                          run.ground.normal != reference.ground.normal))) {
    Fail(run.source, "the ground differs" + tail);
  }
  if (!Near(run.time_step, reference.time_step)) Fail(run.source, "time_step differs" + tail);
  const size_t common = std::min(run.times.size(), reference.times.size());
  for (size_t f = 0; f < common; ++f) {
    if (std::abs(run.times[f] - reference.times[f]) > kTimeTolerance * run.time_step) {
      Fail(run.source, Index("frames", f) + ".time = " + std::to_string(run.times[f]) + ", " +
                           reference.source + " has " + std::to_string(reference.times[f]) +
                           " (different --steps or --frame-every?)");
    }
  }
  auto ended_early = [](const CheckedRun& r, const CheckedRun& other) {
    return r.times.size() < other.times.size() && r.non_finite_from >= 0;
  };
  if (run.times.size() != reference.times.size() && !ended_early(run, reference) &&
      !ended_early(reference, run)) {
    Fail(run.source, "has " + std::to_string(run.times.size()) + " frames, " + reference.source +
                         " has " + std::to_string(reference.times.size()) +
                         " (different --steps or --frame-every?)");
  }
  double max_difference = 0;
  for (size_t i = 0; i < 3 * static_cast<size_t>(run.num_segments); ++i) {
    max_difference = std::max(max_difference, std::abs(run.positions[i] - reference.positions[i]));
  }
  if (max_difference > kSameInitialStateTolerance) {
    std::ostringstream what;
    what << "the initial positions differ from " << reference.source << "'s by up to "
         << max_difference << " m: runs of different scenes cannot be shown side by side";
    Fail(run.source, what.str());
  }
}

// Keeps frames 0, k, 2k, ... and the last one of `run` (indices into the reference's frames).
void ThinFrames(const std::vector<size_t>& kept, CheckedRun* run) {
  const size_t n = run->num_segments;
  std::vector<double> times, positions, orientations;
  std::vector<std::vector<int>> contacts;
  for (size_t f : kept) {
    if (f >= run->times.size()) break;
    times.push_back(run->times[f]);
    contacts.push_back(run->contacts[f]);
    positions.insert(positions.end(), run->positions.begin() + f * n * 3,
                     run->positions.begin() + (f + 1) * n * 3);
    orientations.insert(orientations.end(), run->orientations.begin() + f * n * 4,
                        run->orientations.begin() + (f + 1) * n * 4);
  }
  run->times = std::move(times);
  run->contacts = std::move(contacts);
  run->positions = std::move(positions);
  run->orientations = std::move(orientations);
}

void PutLittleEndian(std::string* out, uint32_t value, int bytes) {
  for (int b = 0; b < bytes; ++b) out->push_back(static_cast<char>((value >> (8 * b)) & 0xFF));
}

void PutFloat32(std::string* out, double value) {
  const float single = static_cast<float>(value);
  uint32_t bits;
  std::memcpy(&bits, &single, 4);
  PutLittleEndian(out, bits, 4);
}

// "Smallest three": the largest component's index in 2 bits (the sign flipped to make it
// positive), the other three in [-1/sqrt 2, 1/sqrt 2] with 10 bits each (error <= 7e-4).
uint32_t PackQuaternion(const double* q) {
  double v[4] = {q[0], q[1], q[2], q[3]};
  const double norm = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
  int largest = 0;
  for (int i = 0; i < 4; ++i) {
    v[i] /= norm;
    if (std::abs(v[i]) > std::abs(v[largest])) largest = i;
  }
  const double sign = v[largest] < 0 ? -1 : 1;
  uint32_t packed = static_cast<uint32_t>(largest) << 30;
  int shift = 20;
  for (int i = 0; i < 4; ++i) {
    if (i == largest) continue;
    const double unit = (sign * v[i] * std::sqrt(2.0) + 1) / 2;  // in [0, 1]
    const long code = std::clamp(std::lround(unit * 1023), 0L, 1023L);
    packed |= static_cast<uint32_t>(code) << shift;
    shift -= 10;
  }
  return packed;
}

constexpr char kBase64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string Base64(const std::string& bytes, size_t begin, size_t end) {
  std::string out;
  out.reserve((end - begin + 2) / 3 * 4);
  for (size_t i = begin; i < end; i += 3) {
    const size_t n = std::min<size_t>(3, end - i);
    uint32_t chunk = static_cast<uint8_t>(bytes[i]) << 16;
    if (n > 1) chunk |= static_cast<uint8_t>(bytes[i + 1]) << 8;
    if (n > 2) chunk |= static_cast<uint8_t>(bytes[i + 2]);
    out.push_back(kBase64[(chunk >> 18) & 63]);
    out.push_back(kBase64[(chunk >> 12) & 63]);
    out.push_back(n > 1 ? kBase64[(chunk >> 6) & 63] : '=');
    out.push_back(n > 2 ? kBase64[chunk & 63] : '=');
  }
  return out;
}

std::string EscapeHtml(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// JSON inside <script>: "</" would end the element; "<\/" is the same JSON string.
std::string JsonForScript(const Json& value) {
  std::string text = value.dump();
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size(); ++i) {
    out += text[i];
    if (text[i] == '<' && i + 1 < text.size() && text[i + 1] == '/') out += '\\';
  }
  return out;
}

std::string FileStem(const std::string& path) { return std::filesystem::path(path).stem().string(); }

std::string DefaultLabel(const CheckedRun& run) {
  if (run.summary.is_object() && run.summary.contains("warm_start") && run.summary.contains("solver") &&
      run.summary["warm_start"].is_string() && run.summary["solver"].is_string()) {
    const std::string warm_start = run.summary["warm_start"].get<std::string>();
    const std::string solver = run.summary["solver"].get<std::string>();
    return warm_start == "none" ? solver : warm_start + " guess, " + solver;
  }
  return FileStem(run.source);
}

std::string ViewerScriptOrThrow(const std::string& context) {
#if WARMSTART_HAVE_VIEWER
  (void)context;
  return viewer::ViewerScript();
#else
  throw UsageError(context + ": this rodsim was built without the viewer: " +
                   std::string(WARMSTART_VIEWER_MISSING_REASON));
#endif
}

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) items.push_back(item);
  return items;
}

Json ReadJsonFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError(path + ": cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  try {
    return Json::parse(text.str());
  } catch (const Json::parse_error& e) {
    throw UsageError(path + ": malformed JSON: " + e.what());
  }
}

}  // namespace

size_t WriteViewPage(const std::vector<ViewRun>& runs, const ViewOptions& options,
                     const std::string& path) {
  if (runs.empty()) throw UsageError("rodsim view: no run to show");
  if (options.frame_every < 1) throw UsageError("--frame-every must be >= 1");
  std::vector<CheckedRun> checked;
  for (const ViewRun& run : runs) {
    CheckedRun c = CheckTrajectory(*run.trajectory, run.trajectory_source);
    c.summary_source = run.summary_source;
    if (run.summary != nullptr && !run.summary->is_null()) CheckSummary(*run.summary, run.summary_source, &c);
    c.label = run.label;
    checked.push_back(std::move(c));
  }
  for (size_t k = 1; k < checked.size(); ++k) CheckSameScene(checked[0], checked[k]);
  const std::string script = ViewerScriptOrThrow(path);

  // The clock: the longest run's frames, thinned.
  size_t longest = 0;
  for (size_t k = 0; k < checked.size(); ++k) {
    if (checked[k].times.size() > checked[longest].times.size()) longest = k;
  }
  const size_t num_frames_in = checked[longest].times.size();
  std::vector<size_t> kept;
  for (size_t f = 0; f < num_frames_in; f += options.frame_every) kept.push_back(f);
  if (kept.back() != num_frames_in - 1) kept.push_back(num_frames_in - 1);
  if (options.frame_every > 1) {
    for (CheckedRun& run : checked) ThinFrames(kept, &run);
  }
  const std::vector<double>& times = checked[longest].times;
  const size_t num_segments = checked[0].num_segments;

  // Labels: given, else from the summary; made unique with the file name.
  for (CheckedRun& run : checked) {
    if (run.label.empty()) run.label = DefaultLabel(run);
  }
  for (size_t a = 0; a < checked.size(); ++a) {
    for (size_t b = a + 1; b < checked.size(); ++b) {
      if (checked[a].label == checked[b].label) {
        checked[b].label += " (" + FileStem(checked[b].source) + ")";
      }
    }
  }

  // The bounding box of every kept position, for the quantisation.
  std::array<double, 3> box_min, box_max;
  box_min.fill(std::numeric_limits<double>::infinity());
  box_max.fill(-std::numeric_limits<double>::infinity());
  for (const CheckedRun& run : checked) {
    for (size_t i = 0; i < run.positions.size(); ++i) {
      box_min[i % 3] = std::min(box_min[i % 3], run.positions[i]);
      box_max[i % 3] = std::max(box_max[i % 3], run.positions[i]);
    }
  }
  std::array<double, 3> box_step;
  double position_error = 0;  // m, the largest rounding error of a quantised coordinate
  for (int a = 0; a < 3; ++a) {
    box_step[a] = std::max((box_max[a] - box_min[a]) / 65535.0, 1e-12);
    position_error = std::max(position_error, box_step[a] / 2);
  }
  const bool quantised = options.precision == ViewPrecision::kQuantised;

  Json meta;
  meta["format"] = 2;
  std::string title = options.title;
  if (title.empty()) {
    const Json& summary = checked[0].summary;
    title = summary.is_object() && summary.contains("scene") && summary["scene"].is_string()
                ? std::filesystem::path(summary["scene"].get<std::string>()).filename().string()
                : FileStem(checked[0].source);
  }
  meta["title"] = title;
  meta["time_step"] = checked[0].time_step;
  meta["num_segments"] = num_segments;
  meta["frame_times"] = times;
  meta["frame_every"] = options.frame_every;
  Json rods = Json::array();
  for (const RodInfo& rod : checked[0].rods) {
    rods.push_back({{"segments", rod.segments}, {"first_segment", rod.first_segment},
                    {"radius", rod.radius}, {"length", rod.length},
                    {"fixed_segments", rod.fixed_segments}});
  }
  meta["rods"] = rods;
  meta["ground"] = checked[0].has_ground
                       ? Json{{"height", checked[0].ground.height}, {"normal", checked[0].ground.normal}}
                       : Json(nullptr);
  meta["precision"] = quantised ? "quantised" : "float32";
  meta["position_box"] = {{"min", box_min}, {"step", box_step}};
  meta["position_error"] = quantised ? position_error : 0.0;

  // Binary chunks: each run's frames in groups, a group's orientations then its positions (so
  // that both start 4-byte aligned for typed-array views), written in frame order with the runs
  // interleaved, after the viewer's script: the page shows the first frames while the browser
  // is still parsing the rest.
  const size_t bytes_per_frame = num_segments * (quantised ? 10 : 28);
  const size_t frames_per_chunk =
      std::clamp<size_t>(kChunkBytes / std::max<size_t>(bytes_per_frame, 1), 1, kMaxFramesPerChunk);
  meta["frames_per_chunk"] = frames_per_chunk;
  std::vector<std::vector<std::string>> run_chunks(checked.size());  // [run][chunk] bytes
  Json run_list = Json::array();
  for (size_t k = 0; k < checked.size(); ++k) {
    const CheckedRun& run = checked[k];
    const size_t num_frames = run.times.size();
    Json chunk_list = Json::array();
    for (size_t first = 0; first < num_frames; first += frames_per_chunk) {
      const size_t end = std::min(num_frames, first + frames_per_chunk);
      std::string bytes;
      bytes.reserve((end - first) * bytes_per_frame);
      for (size_t i = first * num_segments; i < end * num_segments; ++i) {
        if (quantised) {
          PutLittleEndian(&bytes, PackQuaternion(&run.orientations[4 * i]), 4);
        } else {
          for (int c = 0; c < 4; ++c) PutFloat32(&bytes, run.orientations[4 * i + c]);
        }
      }
      for (size_t i = first * num_segments; i < end * num_segments; ++i) {
        for (int a = 0; a < 3; ++a) {
          const double p = run.positions[3 * i + a];
          if (quantised) {
            const long code = std::clamp(std::lround((p - box_min[a]) / box_step[a]), 0L, 65535L);
            PutLittleEndian(&bytes, static_cast<uint32_t>(code), 2);
          } else {
            PutFloat32(&bytes, p);
          }
        }
      }
      const std::string id = "ws-chunk-" + std::to_string(k) + "-" + std::to_string(run_chunks[k].size());
      chunk_list.push_back({{"id", id}, {"first_frame", first}, {"num_frames", end - first},
                            {"bytes", bytes.size()}});
      run_chunks[k].push_back(std::move(bytes));
    }
    Json entry;
    entry["label"] = run.label;
    entry["trajectory"] = run.source;
    entry["summary_file"] = run.summary.is_null() ? Json(nullptr) : Json(run.summary_source);
    entry["summary"] = run.summary;
    entry["num_frames"] = run.times.size();
    entry["non_finite_from"] = run.non_finite_from >= 0 ? Json(run.non_finite_from) : Json(nullptr);
    entry["contacts"] = run.has_contacts ? Json(run.contacts) : Json(nullptr);
    entry["chunks"] = chunk_list;
    if (k > 0) {
      // Per frame: the largest and the root-mean-square distance of a segment centre from the
      // first run's (m), from the unquantised positions.
      Json max_distance = Json::array(), rms_distance = Json::array();
      const CheckedRun& reference = checked[0];
      const size_t common = std::min(run.times.size(), reference.times.size());
      for (size_t f = 0; f < common; ++f) {
        double largest = 0, sum = 0;
        for (size_t s = 0; s < num_segments; ++s) {
          const double* a = &run.positions[3 * (f * num_segments + s)];
          const double* b = &reference.positions[3 * (f * num_segments + s)];
          const double d2 = (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                            (a[2] - b[2]) * (a[2] - b[2]);
          largest = std::max(largest, std::sqrt(d2));
          sum += d2;
        }
        max_distance.push_back(largest);
        rms_distance.push_back(std::sqrt(sum / num_segments));
      }
      entry["difference"] = {{"reference", 0}, {"max", max_distance}, {"rms", rms_distance}};
    } else {
      entry["difference"] = nullptr;
    }
    run_list.push_back(std::move(entry));
  }
  meta["runs"] = run_list;

  // The page, through a temporary file and a rename.
  const std::string temporary = path + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary);
    out << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
        << "<title>" << EscapeHtml(title) << " - rodsim view</title>\n</head>\n<body>\n"
        << "<noscript>This page plays a rod simulation with JavaScript and WebGL.</noscript>\n"
        << "<script type=\"application/json\" id=\"ws-meta\">" << JsonForScript(meta)
        << "</script>\n<script>" << script << "</script>\n";
    for (size_t c = 0;; ++c) {
      bool any = false;
      for (size_t k = 0; k < run_chunks.size(); ++k) {
        if (c >= run_chunks[k].size()) continue;
        any = true;
        const std::string& bytes = run_chunks[k][c];
        out << "<script type=\"application/octet-stream\" id=\"ws-chunk-" << k << "-" << c << "\">"
            << Base64(bytes, 0, bytes.size()) << "</script>\n";
      }
      if (!any) break;
    }
    // The viewer takes a chunk as complete once an element follows it.
    out << "<div id=\"ws-end\" hidden></div>\n</body>\n</html>\n";
    out.close();
    if (!out) {
      std::filesystem::remove(temporary);
      throw UsageError(path + ": cannot write the page");
    }
  }
  const size_t size = std::filesystem::file_size(temporary);
  std::filesystem::rename(temporary, path);
  return size;
}

void RequireViewer(const std::string& flag) { ViewerScriptOrThrow(flag); }

void WriteSimulationView(const std::string& path, const Json& trajectory, const Json& summary,
                         const std::string& scene_source) {
  ViewRun run;
  run.trajectory = &trajectory;
  run.summary = &summary;
  run.trajectory_source = scene_source + " (trajectory of this run)";
  run.summary_source = scene_source + " (summary of this run)";
  const size_t size = WriteViewPage({run}, ViewOptions{}, path);
  std::printf("view: %s (%.1f MB)\n", path.c_str(), size / 1e6);
}

int View(int argc, char** argv) {
  const auto flags = ParseFlags(argc, argv, 2,
                                {"--trajectory", "--summary", "--labels", "--out", "--frame-every",
                                 "--precision", "--title"},
                                {});
  auto flag = [&](const std::string& name) -> const std::string* {
    auto it = flags.find(name);
    return it == flags.end() ? nullptr : &it->second;
  };
  if (flag("--trajectory") == nullptr) throw UsageError("--trajectory FILE[,FILE...] is required");
  if (flag("--out") == nullptr) throw UsageError("--out PAGE.html is required");
  const std::string out = *flag("--out");
  const std::filesystem::path parent = std::filesystem::absolute(out).parent_path();
  if (!std::filesystem::is_directory(parent)) {
    throw UsageError("--out: directory '" + parent.string() + "' does not exist");
  }
  const std::vector<std::string> trajectories = SplitList(*flag("--trajectory"));
  std::vector<std::string> summaries, labels;
  if (const std::string* v = flag("--summary")) summaries = SplitList(*v);
  if (const std::string* v = flag("--labels")) labels = SplitList(*v);
  if (!summaries.empty() && summaries.size() != trajectories.size()) {
    throw UsageError("--summary: " + std::to_string(summaries.size()) + " files for " +
                     std::to_string(trajectories.size()) + " trajectories");
  }
  if (!labels.empty() && labels.size() != trajectories.size()) {
    throw UsageError("--labels: " + std::to_string(labels.size()) + " labels for " +
                     std::to_string(trajectories.size()) + " trajectories");
  }
  ViewOptions options;
  if (const std::string* v = flag("--frame-every")) {
    options.frame_every = ParseInt("--frame-every", *v, 1, 100'000'000);
  }
  if (const std::string* v = flag("--precision")) {
    if (*v == "quantised") {
      options.precision = ViewPrecision::kQuantised;
    } else if (*v == "float32") {
      options.precision = ViewPrecision::kFloat32;
    } else {
      throw UsageError("--precision: '" + *v + "' is not one of quantised, float32");
    }
  }
  if (const std::string* v = flag("--title")) options.title = *v;
  std::vector<Json> documents;  // trajectories, then summaries
  documents.reserve(trajectories.size() + summaries.size());
  for (const std::string& file : trajectories) documents.push_back(ReadJsonFile(file));
  for (const std::string& file : summaries) documents.push_back(ReadJsonFile(file));
  std::vector<ViewRun> runs;
  for (size_t k = 0; k < trajectories.size(); ++k) {
    ViewRun run;
    run.trajectory_source = trajectories[k];
    run.trajectory = &documents[k];
    if (!summaries.empty()) {
      run.summary_source = summaries[k];
      run.summary = &documents[trajectories.size() + k];
    }
    if (!labels.empty()) run.label = labels[k];
    runs.push_back(std::move(run));
  }
  const size_t size = WriteViewPage(runs, options, out);
  std::printf("rodsim view: wrote %s (%zu run%s, %.1f MB)\n", out.c_str(), runs.size(),
              runs.size() == 1 ? "" : "s", size / 1e6);
  return 0;
}

}  // namespace rodsim
