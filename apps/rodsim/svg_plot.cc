// Static side views: one layout (equal axis scaling, nice ticks, the ground line and the region
// below it, centre lines coloured by time with a viridis colour bar) computed once in pixels,
// then written as SVG with text or rasterised into a PNG without text.
#include "svg_plot.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <sstream>

namespace rodsim {
namespace {

constexpr int kWidth = 900, kHeight = 620;
// Plot-area margins (px): tick labels and axis titles on the left and below, the colour bar and
// the legend on the right, title and subtitle above.
constexpr double kLeft = 78, kRight = 200, kTop = 62, kBottom = 56;
// The ground is drawn as a line when its normal is this close to the picture plane (sin 6 deg).
constexpr double kEdgeOnGround = 0.1;

struct Rgb {
  int red, green, blue;
};

// Viridis through five stops, the same as the browser viewer's colour bar.
Rgb Viridis(double t) {
  constexpr std::array<Rgb, 5> kStops = {{{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}}};
  const double x = std::clamp(t, 0.0, 1.0) * (kStops.size() - 1);
  const size_t i = std::min(static_cast<size_t>(x), kStops.size() - 2);
  const double f = x - i;
  auto mix = [&](int a, int b) { return static_cast<int>(std::lround(a + (b - a) * f)); };
  return {mix(kStops[i].red, kStops[i + 1].red), mix(kStops[i].green, kStops[i + 1].green),
          mix(kStops[i].blue, kStops[i + 1].blue)};
}

constexpr Rgb kGroundColour = {122, 92, 58};
constexpr Rgb kBelowGroundColour = {236, 226, 212};
constexpr Rgb kGridColour = {232, 234, 238};
constexpr Rgb kBoxColour = {120, 120, 120};

struct Polyline {
  std::vector<Eigen::Vector2d> points;  // px
  Rgb colour;
  double width;  // px
};

// A tick along one axis: its pixel position and its label.
struct Tick {
  double pixel;
  std::string label;
};

// Everything drawn, in pixels (y down).
struct Picture {
  double box_left, box_top, box_right, box_bottom;
  std::vector<Tick> u_ticks, v_ticks;
  std::vector<Eigen::Vector2d> below_ground;  // convex polygon, empty when not drawn
  std::vector<Eigen::Vector2d> ground_line;   // two points, empty when not drawn
  std::vector<Polyline> rods;
  std::string u_name, v_name, ground_text;
  double first_time = 0, last_time = 0;
  size_t num_frames = 0;
};

// A round step (1, 2 or 5 times a power of ten) near span / 6, and the labels at its multiples.
std::vector<std::pair<double, std::string>> NiceTicks(double lo, double hi) {
  const double raw = (hi - lo) / 6, power = std::pow(10.0, std::floor(std::log10(raw)));
  const double m = raw / power;
  const double step = (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * power;
  const int decimals = std::max(0, -static_cast<int>(std::floor(std::log10(step) + 1e-9)));
  std::vector<std::pair<double, std::string>> ticks;
  for (double k = std::ceil(lo / step); k * step <= hi + 1e-9 * step; k += 1) {
    const double value = k * step;
    char text[32];
    std::snprintf(text, sizeof text, "%.*f", decimals, std::abs(value) < 0.5 * step ? 0.0 : value);
    ticks.emplace_back(value, text);
  }
  return ticks;
}

// Sutherland-Hodgman: the part of `polygon` where a . p <= c.
std::vector<Eigen::Vector2d> ClipHalfPlane(const std::vector<Eigen::Vector2d>& polygon,
                                           const Eigen::Vector2d& a, double c) {
  std::vector<Eigen::Vector2d> out;
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Eigen::Vector2d& p = polygon[i];
    const Eigen::Vector2d& q = polygon[(i + 1) % polygon.size()];
    const double dp = a.dot(p) - c, dq = a.dot(q) - c;
    if (dp <= 0) out.push_back(p);
    if ((dp < 0) != (dq < 0) && dp != dq) out.push_back(p + (q - p) * (dp / (dp - dq)));
  }
  return out;
}

std::string Number(double value) {
  std::ostringstream text;
  text.precision(4);
  text << value;
  return text.str();
}

Picture Layout(const std::vector<PlotFrame>& frames, const SideViewOptions& options) {
  const int a = options.plane == PlotPlane::kYZ ? 1 : 0;
  const int b = options.plane == PlotPlane::kXY ? 1 : 2;
  const int c = 3 - a - b;
  const char* names = "xyz";
  Picture picture;
  picture.u_name = std::string(1, names[a]) + " (m)";
  picture.v_name = std::string(1, names[b]) + " (m)";
  picture.num_frames = frames.size();
  if (!frames.empty()) picture.first_time = frames.front().time, picture.last_time = frames.back().time;

  // Data bounds in the plane, and the mean depth (for a slightly tilted ground).
  double min_u = std::numeric_limits<double>::infinity(), max_u = -min_u, min_v = min_u, max_v = -min_u;
  double depth_sum = 0;
  size_t count = 0;
  for (const PlotFrame& frame : frames) {
    for (const auto& rod : frame.rods) {
      for (const Eigen::Vector3d& p : rod) {
        if (!p.allFinite()) continue;
        min_u = std::min(min_u, p[a]), max_u = std::max(max_u, p[a]);
        min_v = std::min(min_v, p[b]), max_v = std::max(max_v, p[b]);
        depth_sum += p[c];
        ++count;
      }
    }
  }
  if (count == 0) min_u = max_u = min_v = max_v = 0;
  const double depth = count > 0 ? depth_sum / count : 0;
  const Eigen::Vector3d& n = options.ground_normal;
  const bool ground_line = options.has_ground && std::abs(n[c]) < kEdgeOnGround;
  // The ground, in the plane: n_a u + n_b v = h - n_c depth; kept inside the bounds.
  const Eigen::Vector2d ground_normal(n[a], n[b]);
  const double ground_offset = options.ground_height - n[c] * depth;
  if (ground_line) {
    const double mid_u = (min_u + max_u) / 2, mid_v = (min_v + max_v) / 2;
    if (std::abs(n[b]) >= std::abs(n[a])) {
      const double v = (ground_offset - n[a] * mid_u) / n[b];
      min_v = std::min(min_v, v), max_v = std::max(max_v, v);
    } else {
      const double u = (ground_offset - n[b] * mid_v) / n[a];
      min_u = std::min(min_u, u), max_u = std::max(max_u, u);
    }
  }
  // Pad by 6% and fill the plot area with equal scaling about the data's centre.
  const double span = std::max({max_u - min_u, max_v - min_v, 1e-6});
  min_u -= 0.06 * span, max_u += 0.06 * span, min_v -= 0.06 * span, max_v += 0.06 * span;
  const double area_width = kWidth - kLeft - kRight, area_height = kHeight - kTop - kBottom;
  const double scale = std::min(area_width / (max_u - min_u), area_height / (max_v - min_v));
  const double centre_u = (min_u + max_u) / 2, centre_v = (min_v + max_v) / 2;
  min_u = centre_u - area_width / scale / 2, max_u = centre_u + area_width / scale / 2;
  min_v = centre_v - area_height / scale / 2, max_v = centre_v + area_height / scale / 2;
  auto to_pixel = [&](double u, double v) {
    return Eigen::Vector2d(kLeft + (u - min_u) * scale, kTop + (max_v - v) * scale);
  };
  picture.box_left = kLeft, picture.box_top = kTop;
  picture.box_right = kLeft + area_width, picture.box_bottom = kTop + area_height;
  for (const auto& [value, label] : NiceTicks(min_u, max_u)) picture.u_ticks.push_back({to_pixel(value, 0).x(), label});
  for (const auto& [value, label] : NiceTicks(min_v, max_v)) picture.v_ticks.push_back({to_pixel(0, value).y(), label});

  if (ground_line) {
    const std::vector<Eigen::Vector2d> box = {{min_u, min_v}, {max_u, min_v}, {max_u, max_v}, {min_u, max_v}};
    for (const Eigen::Vector2d& p : ClipHalfPlane(box, ground_normal, ground_offset)) {
      picture.below_ground.push_back(to_pixel(p.x(), p.y()));
    }
    // The line: the clipped polygon's points on the ground.
    for (const Eigen::Vector2d& p : ClipHalfPlane(box, ground_normal, ground_offset)) {
      if (std::abs(ground_normal.dot(p) - ground_offset) < 1e-9 * (1 + std::abs(ground_offset)) * span) {
        picture.ground_line.push_back(to_pixel(p.x(), p.y()));
      }
    }
    if (picture.ground_line.size() != 2) picture.ground_line.clear();
    picture.ground_text = "ground (" + std::string(1, names[std::abs(n[b]) >= std::abs(n[a]) ? b : a]) +
                          " = " + Number(options.ground_height) + " m)";
  } else if (options.has_ground) {
    picture.ground_text = "ground: faces the viewer";
  }

  for (size_t f = 0; f < frames.size(); ++f) {
    const double t = picture.last_time > picture.first_time
                         ? (frames[f].time - picture.first_time) / (picture.last_time - picture.first_time)
                         : 1.0;
    for (const auto& rod : frames[f].rods) {
      Polyline line{{}, Viridis(t), f + 1 == frames.size() ? 3.0 : 1.8};
      for (const Eigen::Vector3d& p : rod) {
        if (p.allFinite()) line.points.push_back(to_pixel(p[a], p[b]));
      }
      picture.rods.push_back(std::move(line));
    }
  }
  return picture;
}

std::string Escape(const std::string& text) {
  std::string out;
  for (char ch : text) {
    switch (ch) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += ch;
    }
  }
  return out;
}

std::string Colour(const Rgb& c) {
  return "rgb(" + std::to_string(c.red) + "," + std::to_string(c.green) + "," + std::to_string(c.blue) + ")";
}

// The colour bar's place (px): right of the plot area.
constexpr double kBarLeft = kWidth - kRight + 28, kBarWidth = 16, kBarTop = kTop + 18, kBarHeight = 200;

}  // namespace

bool ParsePlotPlane(const std::string& text, PlotPlane* plane) {
  if (text == "xy") *plane = PlotPlane::kXY;
  else if (text == "xz") *plane = PlotPlane::kXZ;
  else if (text == "yz") *plane = PlotPlane::kYZ;
  else return false;
  return true;
}

std::string RenderSideViewSvg(const std::vector<PlotFrame>& frames, const SideViewOptions& options) {
  const Picture p = Layout(frames, options);
  std::ostringstream svg;
  svg.precision(6);
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kWidth << "\" height=\"" << kHeight
      << "\" viewBox=\"0 0 " << kWidth << " " << kHeight << "\" font-family=\"sans-serif\">\n";
  svg << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  const std::string plane = p.u_name.substr(0, 1) + "-" + p.v_name.substr(0, 1);
  svg << "<text x=\"" << kWidth / 2.0 << "\" y=\"24\" text-anchor=\"middle\" font-size=\"17\">"
      << Escape(options.title) << ": rods over time, " << plane << " plane</text>\n";
  svg << "<text x=\"" << kWidth / 2.0 << "\" y=\"44\" text-anchor=\"middle\" font-size=\"12\" fill=\"#555\">"
      << "centre lines through the joint points at " << p.num_frames << " instants, t = "
      << Number(p.first_time) << " s to " << Number(p.last_time) << " s; equal axis scales</text>\n";
  const double width = p.box_right - p.box_left, height = p.box_bottom - p.box_top;
  svg << "<defs><clipPath id=\"area\"><rect x=\"" << p.box_left << "\" y=\"" << p.box_top << "\" width=\""
      << width << "\" height=\"" << height << "\"/></clipPath></defs>\n";
  // Grid at the ticks, then the region below the ground.
  svg << "<g stroke=\"" << Colour(kGridColour) << "\" stroke-width=\"1\">\n";
  for (const Tick& t : p.u_ticks) {
    svg << "<line x1=\"" << t.pixel << "\" y1=\"" << p.box_top << "\" x2=\"" << t.pixel << "\" y2=\"" << p.box_bottom << "\"/>\n";
  }
  for (const Tick& t : p.v_ticks) {
    svg << "<line x1=\"" << p.box_left << "\" y1=\"" << t.pixel << "\" x2=\"" << p.box_right << "\" y2=\"" << t.pixel << "\"/>\n";
  }
  svg << "</g>\n";
  if (!p.below_ground.empty()) {
    svg << "<polygon fill=\"" << Colour(kBelowGroundColour) << "\" points=\"";
    for (const Eigen::Vector2d& q : p.below_ground) svg << q.x() << "," << q.y() << " ";
    svg << "\"/>\n";
  }
  if (!p.ground_line.empty()) {
    svg << "<line x1=\"" << p.ground_line[0].x() << "\" y1=\"" << p.ground_line[0].y() << "\" x2=\""
        << p.ground_line[1].x() << "\" y2=\"" << p.ground_line[1].y() << "\" stroke=\"" << Colour(kGroundColour)
        << "\" stroke-width=\"2.5\"/>\n";
  }
  svg << "<g clip-path=\"url(#area)\" fill=\"none\" stroke-linejoin=\"round\" stroke-linecap=\"round\">\n";
  for (const Polyline& line : p.rods) {
    svg << "<polyline stroke=\"" << Colour(line.colour) << "\" stroke-width=\"" << line.width << "\" points=\"";
    for (const Eigen::Vector2d& q : line.points) svg << q.x() << "," << q.y() << " ";
    svg << "\"/>\n";
  }
  svg << "</g>\n";
  // Axes: the box, ticks with labels in metres, the axis titles.
  svg << "<rect x=\"" << p.box_left << "\" y=\"" << p.box_top << "\" width=\"" << width << "\" height=\""
      << height << "\" fill=\"none\" stroke=\"" << Colour(kBoxColour) << "\"/>\n";
  svg << "<g font-size=\"12\" fill=\"#333\">\n";
  for (const Tick& t : p.u_ticks) {
    svg << "<line x1=\"" << t.pixel << "\" y1=\"" << p.box_bottom << "\" x2=\"" << t.pixel << "\" y2=\""
        << p.box_bottom + 5 << "\" stroke=\"#333\"/>\n<text x=\"" << t.pixel << "\" y=\"" << p.box_bottom + 18
        << "\" text-anchor=\"middle\">" << t.label << "</text>\n";
  }
  for (const Tick& t : p.v_ticks) {
    svg << "<line x1=\"" << p.box_left - 5 << "\" y1=\"" << t.pixel << "\" x2=\"" << p.box_left << "\" y2=\""
        << t.pixel << "\" stroke=\"#333\"/>\n<text x=\"" << p.box_left - 8 << "\" y=\"" << t.pixel + 4
        << "\" text-anchor=\"end\">" << t.label << "</text>\n";
  }
  svg << "<text x=\"" << (p.box_left + p.box_right) / 2 << "\" y=\"" << p.box_bottom + 40
      << "\" text-anchor=\"middle\" font-size=\"14\">" << p.u_name << "</text>\n";
  svg << "<text transform=\"translate(" << p.box_left - 52 << "," << (p.box_top + p.box_bottom) / 2
      << ") rotate(-90)\" text-anchor=\"middle\" font-size=\"14\">" << p.v_name << "</text>\n";
  svg << "</g>\n";
  // Colour bar for time (first instant at the bottom), then the legend.
  svg << "<defs><linearGradient id=\"time\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">\n";
  for (int k = 0; k <= 4; ++k) {
    svg << "<stop offset=\"" << k / 4.0 << "\" stop-color=\"" << Colour(Viridis(k / 4.0)) << "\"/>\n";
  }
  svg << "</linearGradient></defs>\n";
  svg << "<g font-size=\"12\" fill=\"#333\">\n";
  svg << "<text x=\"" << kBarLeft - 4 << "\" y=\"" << kBarTop - 12 << "\">time (s)</text>\n";
  svg << "<rect x=\"" << kBarLeft << "\" y=\"" << kBarTop << "\" width=\"" << kBarWidth << "\" height=\""
      << kBarHeight << "\" fill=\"url(#time)\" stroke=\"#666\"/>\n";
  for (int k = 0; k <= 4; ++k) {
    const double y = kBarTop + kBarHeight * (1 - k / 4.0);
    svg << "<line x1=\"" << kBarLeft + kBarWidth << "\" y1=\"" << y << "\" x2=\"" << kBarLeft + kBarWidth + 4
        << "\" y2=\"" << y << "\" stroke=\"#333\"/><text x=\"" << kBarLeft + kBarWidth + 7 << "\" y=\"" << y + 4
        << "\">" << Number(p.first_time + (p.last_time - p.first_time) * k / 4.0) << "</text>\n";
  }
  double y = kBarTop + kBarHeight + 36;
  auto legend_line = [&](const Rgb& colour, double stroke, const std::string& text) {
    svg << "<line x1=\"" << kBarLeft - 4 << "\" y1=\"" << y - 4 << "\" x2=\"" << kBarLeft + 22 << "\" y2=\""
        << y - 4 << "\" stroke=\"" << Colour(colour) << "\" stroke-width=\"" << stroke << "\"/><text x=\""
        << kBarLeft + 28 << "\" y=\"" << y << "\">" << Escape(text) << "</text>\n";
    y += 20;
  };
  legend_line(Viridis(0.5), 1.8, "rod centre line");
  svg << "<text x=\"" << kBarLeft + 28 << "\" y=\"" << y - 6 << "\" font-size=\"11\" fill=\"#666\">"
      << "(colour: time, bar above)</text>\n";
  y += 12;
  legend_line(Viridis(1), 3, "last instant");
  if (!p.ground_line.empty()) {
    legend_line(kGroundColour, 2.5, p.ground_text);
  } else if (!p.ground_text.empty()) {
    svg << "<text x=\"" << kBarLeft - 4 << "\" y=\"" << y << "\" font-size=\"11\">" << Escape(p.ground_text)
        << "</text>\n<text x=\"" << kBarLeft - 4 << "\" y=\"" << y + 14 << "\" font-size=\"11\">"
        << "(not drawn in this plane)</text>\n";
  }
  svg << "</g>\n</svg>\n";
  return svg.str();
}

namespace {

uint32_t Crc32(const std::string& data, size_t begin, size_t end) {
  static uint32_t table[256];
  static bool initialised = false;
  if (!initialised) {
    for (uint32_t n = 0; n < 256; ++n) {
      uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      table[n] = c;
    }
    initialised = true;
  }
  uint32_t crc = 0xFFFFFFFFu;
  for (size_t i = begin; i < end; ++i) {
    crc = table[(crc ^ static_cast<unsigned char>(data[i])) & 0xFF] ^ (crc >> 8);
  }
  return crc ^ 0xFFFFFFFFu;
}

void PutBigEndian(std::string* out, uint32_t value) {
  for (int shift = 24; shift >= 0; shift -= 8) out->push_back(static_cast<char>((value >> shift) & 0xFF));
}

void PutChunk(std::string* png, const char* type, const std::string& data) {
  PutBigEndian(png, static_cast<uint32_t>(data.size()));
  const size_t start = png->size();
  png->append(type, 4);
  png->append(data);
  PutBigEndian(png, Crc32(*png, start, png->size()));
}

// An RGB raster with thick-line and convex-polygon drawing.
class Raster {
 public:
  Raster() : pixels_(3 * kWidth * kHeight, 255) {}

  void Put(int x, int y, const Rgb& c) {
    if (x < 0 || y < 0 || x >= kWidth || y >= kHeight) return;
    unsigned char* p = &pixels_[3 * (static_cast<size_t>(y) * kWidth + x)];
    p[0] = static_cast<unsigned char>(c.red), p[1] = static_cast<unsigned char>(c.green);
    p[2] = static_cast<unsigned char>(c.blue);
  }

  void Line(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Rgb& c, double width) {
    const int radius = std::max(0, static_cast<int>(std::lround(width / 2 - 0.25)));
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm())));
    for (int k = 0; k <= steps; ++k) {
      const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(k) / steps);
      for (int dy = -radius; dy <= radius; ++dy) {
        for (int dx = -radius; dx <= radius; ++dx) {
          Put(static_cast<int>(std::lround(p.x())) + dx, static_cast<int>(std::lround(p.y())) + dy, c);
        }
      }
    }
  }

  // Fills the convex polygon (either orientation).
  void Polygon(const std::vector<Eigen::Vector2d>& polygon, const Rgb& c) {
    if (polygon.size() < 3) return;
    for (int y = 0; y < kHeight; ++y) {
      for (int x = 0; x < kWidth; ++x) {
        int sign = 0;
        bool inside = true;
        for (size_t i = 0; i < polygon.size() && inside; ++i) {
          const Eigen::Vector2d e = polygon[(i + 1) % polygon.size()] - polygon[i];
          const Eigen::Vector2d d = Eigen::Vector2d(x + 0.5, y + 0.5) - polygon[i];
          const double cross = e.x() * d.y() - e.y() * d.x();
          if (cross == 0) continue;
          const int s = cross > 0 ? 1 : -1;
          if (sign == 0) sign = s;
          inside = s == sign;
        }
        if (inside) Put(x, y, c);
      }
    }
  }

  std::string Png() const {
    // Raw scanlines (filter byte 0) in stored deflate blocks of at most 65535 bytes.
    std::string raw;
    raw.reserve((3 * kWidth + 1) * kHeight);
    for (int y = 0; y < kHeight; ++y) {
      raw.push_back(0);
      raw.append(reinterpret_cast<const char*>(&pixels_[3 * static_cast<size_t>(y) * kWidth]), 3 * kWidth);
    }
    std::string zlib = {0x78, 0x01};
    for (size_t offset = 0; offset < raw.size(); offset += 65535) {
      const size_t length = std::min<size_t>(65535, raw.size() - offset);
      zlib.push_back(offset + length == raw.size() ? 1 : 0);
      zlib.push_back(static_cast<char>(length & 0xFF));
      zlib.push_back(static_cast<char>(length >> 8));
      zlib.push_back(static_cast<char>(~length & 0xFF));
      zlib.push_back(static_cast<char>((~length >> 8) & 0xFF));
      zlib.append(raw, offset, length);
    }
    uint32_t a = 1, b = 0;
    for (unsigned char c : raw) {
      a = (a + c) % 65521;
      b = (b + a) % 65521;
    }
    PutBigEndian(&zlib, (b << 16) | a);
    std::string png = "\x89PNG\r\n\x1a\n";
    std::string header;
    PutBigEndian(&header, kWidth);
    PutBigEndian(&header, kHeight);
    header += std::string{8, 2, 0, 0, 0};  // 8-bit RGB, deflate, no filter, no interlace
    PutChunk(&png, "IHDR", header);
    PutChunk(&png, "IDAT", zlib);
    PutChunk(&png, "IEND", "");
    return png;
  }

 private:
  std::vector<unsigned char> pixels_;
};

}  // namespace

std::string RenderSideViewPng(const std::vector<PlotFrame>& frames, const SideViewOptions& options) {
  const Picture p = Layout(frames, options);
  Raster raster;
  for (const Tick& t : p.u_ticks) raster.Line({t.pixel, p.box_top}, {t.pixel, p.box_bottom}, kGridColour, 1);
  for (const Tick& t : p.v_ticks) raster.Line({p.box_left, t.pixel}, {p.box_right, t.pixel}, kGridColour, 1);
  raster.Polygon(p.below_ground, kBelowGroundColour);
  if (!p.ground_line.empty()) raster.Line(p.ground_line[0], p.ground_line[1], kGroundColour, 3);
  for (const Polyline& line : p.rods) {
    for (size_t i = 1; i < line.points.size(); ++i) raster.Line(line.points[i - 1], line.points[i], line.colour, line.width);
  }
  const Eigen::Vector2d corners[4] = {{p.box_left, p.box_top}, {p.box_right, p.box_top},
                                      {p.box_right, p.box_bottom}, {p.box_left, p.box_bottom}};
  for (int i = 0; i < 4; ++i) raster.Line(corners[i], corners[(i + 1) % 4], kBoxColour, 1);
  // Colour bar (first instant at the bottom).
  for (int row = 0; row < kBarHeight; ++row) {
    const Rgb c = Viridis(1 - row / (kBarHeight - 1.0));
    raster.Line({kBarLeft, kBarTop + row}, {kBarLeft + kBarWidth, kBarTop + row}, c, 1);
  }
  return raster.Png();
}

}  // namespace rodsim
