// SVG side view: frames drawn as polylines, colour from light to dark blue with time, equal
// axis scaling, a frame with axis labels in metres.
#include "svg_plot.h"

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <limits>
#include <sstream>

namespace rodsim {
namespace {

std::string Escape(const std::string& text) {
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

// The x-y bounding box of every finite joint point of every frame, padded by 5% of its larger
// side (at least 1e-6 m), shared by the SVG and PNG views.
struct PlotBounds {
  double min_x, max_x, min_y, max_y;
};
PlotBounds PaddedBounds(const std::vector<PlotFrame>& frames) {
  double min_x = std::numeric_limits<double>::infinity(), max_x = -min_x;
  double min_y = min_x, max_y = -min_x;
  for (const PlotFrame& frame : frames) {
    for (const auto& rod : frame.rods) {
      for (const Eigen::Vector3d& p : rod) {
        if (!p.allFinite()) continue;
        min_x = std::min(min_x, p.x()), max_x = std::max(max_x, p.x());
        min_y = std::min(min_y, p.y()), max_y = std::max(max_y, p.y());
      }
    }
  }
  if (!(min_x <= max_x)) min_x = max_x = min_y = max_y = 0;
  const double span = std::max({max_x - min_x, max_y - min_y, 1e-6});
  const double pad = 0.05 * span;
  return {min_x - pad, max_x + pad, min_y - pad, max_y + pad};
}

// Light blue for the first frame to dark blue for the last, shared by the SVG and PNG views.
struct Colour {
  int red, green, blue;
};
Colour FrameColour(size_t frame, size_t num_frames) {
  const double t = num_frames > 1 ? static_cast<double>(frame) / (num_frames - 1) : 1.0;
  return {static_cast<int>(std::lround(200 - 180 * t)), static_cast<int>(std::lround(220 - 160 * t)),
          static_cast<int>(std::lround(255 - 95 * t))};
}

}  // namespace

std::string RenderSideViewSvg(const std::vector<PlotFrame>& frames, const std::string& title) {
  constexpr double kWidth = 800, kHeight = 600, kMargin = 60;
  const auto [min_x, max_x, min_y, max_y] = PaddedBounds(frames);
  const double scale = std::min((kWidth - 2 * kMargin) / (max_x - min_x),
                                (kHeight - 2 * kMargin) / (max_y - min_y));
  auto sx = [&](double x) { return kMargin + (x - min_x) * scale; };
  auto sy = [&](double y) { return kHeight - kMargin - (y - min_y) * scale; };

  std::ostringstream svg;
  svg.precision(6);
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kWidth << "\" height=\""
      << kHeight << "\" viewBox=\"0 0 " << kWidth << " " << kHeight << "\">\n";
  svg << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg << "<text x=\"" << kWidth / 2 << "\" y=\"24\" text-anchor=\"middle\" font-family=\"sans-serif\""
      << " font-size=\"16\">" << Escape(title) << "</text>\n";
  const double box_right = sx(max_x), box_bottom = sy(min_y);
  svg << "<rect x=\"" << sx(min_x) << "\" y=\"" << sy(max_y) << "\" width=\""
      << box_right - sx(min_x) << "\" height=\"" << box_bottom - sy(max_y)
      << "\" fill=\"none\" stroke=\"#999\"/>\n";
  // Axis labels at the corners of the box.
  svg << "<g font-family=\"sans-serif\" font-size=\"12\" fill=\"#444\">\n";
  svg << "<text x=\"" << sx(min_x) << "\" y=\"" << box_bottom + 16 << "\">x = " << min_x
      << " m</text>\n";
  svg << "<text x=\"" << box_right << "\" y=\"" << box_bottom + 16
      << "\" text-anchor=\"end\">x = " << max_x << " m</text>\n";
  svg << "<text x=\"" << sx(min_x) - 6 << "\" y=\"" << box_bottom
      << "\" text-anchor=\"end\">y = " << min_y << "</text>\n";
  svg << "<text x=\"" << sx(min_x) - 6 << "\" y=\"" << sy(max_y) + 12
      << "\" text-anchor=\"end\">y = " << max_y << "</text>\n";
  if (!frames.empty()) {
    svg << "<text x=\"" << box_right << "\" y=\"" << sy(max_y) - 8
        << "\" text-anchor=\"end\">t = " << frames.front().time << " s (light) to "
        << frames.back().time << " s (dark)</text>\n";
  }
  svg << "</g>\n";
  const double stroke = 2.0;
  for (size_t f = 0; f < frames.size(); ++f) {
    const auto [red, green, blue] = FrameColour(f, frames.size());
    for (const auto& rod : frames[f].rods) {
      svg << "<polyline fill=\"none\" stroke=\"rgb(" << red << "," << green << "," << blue
          << ")\" stroke-width=\"" << stroke << "\" points=\"";
      for (const Eigen::Vector3d& p : rod) {
        if (!p.allFinite()) continue;
        svg << sx(p.x()) << "," << sy(p.y()) << " ";
      }
      svg << "\"/>\n";
    }
  }
  svg << "</svg>\n";
  return svg.str();
}

}  // namespace rodsim

namespace rodsim {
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

}  // namespace

std::string RenderSideViewPng(const std::vector<PlotFrame>& frames) {
  constexpr int kWidth = 800, kHeight = 600, kMargin = 40;
  std::vector<unsigned char> pixels(3 * kWidth * kHeight, 255);
  const auto [min_x, max_x, min_y, max_y] = PaddedBounds(frames);
  const double scale = std::min((kWidth - 2.0 * kMargin) / (max_x - min_x),
                                (kHeight - 2.0 * kMargin) / (max_y - min_y));
  auto plot = [&](double px, double py, int red, int green, int blue) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const int ix = static_cast<int>(std::lround(px)) + dx;
        const int iy = static_cast<int>(std::lround(py)) + dy;
        if (ix < 0 || iy < 0 || ix >= kWidth || iy >= kHeight) continue;
        unsigned char* pixel = &pixels[3 * (iy * kWidth + ix)];
        pixel[0] = static_cast<unsigned char>(red);
        pixel[1] = static_cast<unsigned char>(green);
        pixel[2] = static_cast<unsigned char>(blue);
      }
    }
  };
  auto to_pixel = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector2d(kMargin + (p.x() - min_x) * scale,
                           kHeight - kMargin - (p.y() - min_y) * scale);
  };
  // The frame of the plot area.
  for (int x = kMargin / 2; x < kWidth - kMargin / 2; ++x) {
    plot(x, kMargin / 2, 200, 200, 200);
    plot(x, kHeight - kMargin / 2, 200, 200, 200);
  }
  for (int y = kMargin / 2; y < kHeight - kMargin / 2; ++y) {
    plot(kMargin / 2, y, 200, 200, 200);
    plot(kWidth - kMargin / 2, y, 200, 200, 200);
  }
  for (size_t f = 0; f < frames.size(); ++f) {
    const auto [red, green, blue] = FrameColour(f, frames.size());
    for (const auto& rod : frames[f].rods) {
      for (size_t i = 1; i < rod.size(); ++i) {
        if (!rod[i - 1].allFinite() || !rod[i].allFinite()) continue;
        const Eigen::Vector2d a = to_pixel(rod[i - 1]), b = to_pixel(rod[i]);
        const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm())));
        for (int k = 0; k <= steps; ++k) {
          const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(k) / steps);
          plot(p.x(), p.y(), red, green, blue);
        }
      }
    }
  }
  // Raw scanlines (filter byte 0) in stored deflate blocks of at most 65535 bytes.
  std::string raw;
  raw.reserve((3 * kWidth + 1) * kHeight);
  for (int y = 0; y < kHeight; ++y) {
    raw.push_back(0);
    raw.append(reinterpret_cast<const char*>(&pixels[3 * y * kWidth]), 3 * kWidth);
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

}  // namespace rodsim
