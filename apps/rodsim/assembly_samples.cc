// Random trees and nets from ranges of their generators' keys (see the header).
#include "assembly_samples.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <numbers>
#include <utility>

#include "warmstart/option_schema.h"

namespace rodsim {

namespace {

// "8" or "0.15": a range end as the messages print it.
std::string Text(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", value);
  return text;
}

// The net both ends of every range give (min or max of each key), for the generator's schema.
rod::NetOptions NetAtEnd(const NetRanges& ranges, bool high) {
  rod::NetOptions net;
  net.rows = high ? ranges.max_rows : ranges.min_rows;
  net.columns = high ? ranges.max_columns : ranges.min_columns;
  net.spacing = high ? ranges.max_spacing : ranges.min_spacing;
  net.segments_per_cell = high ? ranges.max_segments_per_cell : ranges.min_segments_per_cell;
  net.radius = high ? ranges.max_radius : ranges.min_radius;
  return net;
}

struct Range {
  const char* key;
  double low, high;
};

// The message of the first range whose min is above its max (written so that a NaN end fails
// too), "" if there is none.
std::string OrderMessage(std::initializer_list<Range> ranges) {
  for (const Range& range : ranges) {
    if (!(range.low <= range.high)) {
      return warmstart::OutOfRangeMessage(std::string("max_") + range.key, Text(range.high),
                                          std::string(">= min_") + range.key + " = " +
                                              Text(range.low));
    }
  }
  return "";
}

// E = 10^U Pa must stay a positive finite number at both ends: the message if not, else "".
std::string ExponentMessage(double min_exponent, double max_exponent) {
  const std::pair<const char*, double> exponents[] = {
      {"min_log10_young_modulus", min_exponent}, {"max_log10_young_modulus", max_exponent}};
  for (const auto& [key, exponent] : exponents) {
    if (!(exponent >= -30 && exponent <= 30)) {
      return warmstart::OutOfRangeMessage(key, Text(exponent), "[-30, 30]");
    }
  }
  return "";
}

// The tree both ends of every range give, for the generator's schema.
rod::TreeOptions TreeAtEnd(const TreeRanges& ranges, bool high) {
  rod::TreeOptions tree;
  tree.depth = high ? ranges.max_depth : ranges.min_depth;
  tree.branching = high ? ranges.max_branching : ranges.min_branching;
  tree.branch_angle_deg = high ? ranges.max_branch_angle_deg : ranges.min_branch_angle_deg;
  tree.length = high ? ranges.max_length : ranges.min_length;
  tree.radius = high ? ranges.max_radius : ranges.min_radius;
  tree.length_ratio = high ? ranges.max_length_ratio : ranges.min_length_ratio;
  tree.radius_ratio = high ? ranges.max_radius_ratio : ranges.min_radius_ratio;
  tree.segments = high ? ranges.max_segments : ranges.min_segments;
  return tree;
}

}  // namespace

bool TreeRanges::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "tree ranges: " + message;
    return false;
  };
  std::string message = OrderMessage(
      {{"depth", double(min_depth), double(max_depth)},
       {"branching", double(min_branching), double(max_branching)},
       {"branch_angle_deg", min_branch_angle_deg, max_branch_angle_deg},
       {"length", min_length, max_length},
       {"radius", min_radius, max_radius},
       {"length_ratio", min_length_ratio, max_length_ratio},
       {"radius_ratio", min_radius_ratio, max_radius_ratio},
       {"log10_young_modulus", min_log10_young_modulus, max_log10_young_modulus},
       {"segments", double(min_segments), double(max_segments)}});
  if (!message.empty()) return fail(message);
  // Both ends inside the generator's range of each key (its own message, key and range).
  if (!rod::TreeSchema().Validate(TreeAtEnd(*this, false), "min_", &message) ||
      !rod::TreeSchema().Validate(TreeAtEnd(*this, true), "max_", &message)) {
    return fail(message);
  }
  message = ExponentMessage(min_log10_young_modulus, max_log10_young_modulus);
  if (!message.empty()) return fail(message);
  // SampleTree draws the depth from [min_depth, 3] when it draws three or more children.
  if (max_branching >= 3 && min_depth > 3) {
    return fail(warmstart::OutOfRangeMessage("min_depth", std::to_string(min_depth),
                                             "<= 3 while max_branching >= 3 (a tree with three "
                                             "or more children per rod has at most depth 3)"));
  }
  return true;
}

std::string TreeRanges::Describe() const {
  char text[512];
  std::snprintf(text, sizeof(text),
                "tree: depth %d..%d (at most 3 with branching 3), branching %d..%d, branch angle "
                "U(%g,%g) deg, stem length U(%g,%g) m, radius U(%g,%g) m, length ratio U(%g,%g), "
                "radius ratio U(%g,%g), E = 10^U(%g,%g) Pa, %d..%d segments per rod, elastic "
                "junctions, rho 1000 kg/m^3, pinned base",
                min_depth, max_depth, min_branching, max_branching, min_branch_angle_deg, max_branch_angle_deg,
                min_length, max_length, min_radius, max_radius, min_length_ratio, max_length_ratio,
                min_radius_ratio, max_radius_ratio, min_log10_young_modulus,
                max_log10_young_modulus, min_segments, max_segments);
  return text;
}

rod::TreeOptions SampleTree(const TreeRanges& ranges, std::mt19937& random) {
  auto uniform = [&](double low, double high) {
    return std::uniform_real_distribution<double>(low, high)(random);
  };
  auto integer = [&](int low, int high) { return std::uniform_int_distribution<int>(low, high)(random); };
  rod::TreeOptions tree;
  tree.branching = integer(ranges.min_branching, ranges.max_branching);
  tree.depth = integer(ranges.min_depth, tree.branching >= 3 ? std::min(3, ranges.max_depth)
                                                             : ranges.max_depth);
  tree.branch_angle_deg = uniform(ranges.min_branch_angle_deg, ranges.max_branch_angle_deg);
  tree.length = uniform(ranges.min_length, ranges.max_length);
  tree.radius = uniform(ranges.min_radius, ranges.max_radius);
  tree.length_ratio = uniform(ranges.min_length_ratio, ranges.max_length_ratio);
  tree.radius_ratio = uniform(ranges.min_radius_ratio, ranges.max_radius_ratio);
  tree.young_modulus =
      std::pow(10.0, uniform(ranges.min_log10_young_modulus, ranges.max_log10_young_modulus));
  tree.segments = integer(ranges.min_segments, ranges.max_segments);
  tree.density = 1000;
  tree.junction = rod::JunctionType::kElastic;
  return tree;
}

rod::AssemblySampler TreeSampler(const TreeRanges& ranges) {
  return [ranges](std::mt19937& random, std::vector<rod::RodDescription>* rods,
                  std::vector<rod::JunctionDescription>* junctions, std::string* error) {
    if (!ranges.IsValid(error)) return false;
    const rod::TreeOptions tree = SampleTree(ranges, random);
    if (!tree.IsValid(error)) return false;
    rods->clear();
    junctions->clear();
    rod::GenerateTree(tree, rods, junctions);
    return true;
  };
}


bool NetRanges::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "net ranges: " + message;
    return false;
  };
  const std::string order = OrderMessage(
      {{"rows", double(min_rows), double(max_rows)},
       {"columns", double(min_columns), double(max_columns)},
       {"spacing", min_spacing, max_spacing},
       {"segments_per_cell", double(min_segments_per_cell), double(max_segments_per_cell)},
       {"radius", min_radius, max_radius},
       {"log10_young_modulus", min_log10_young_modulus, max_log10_young_modulus}});
  if (!order.empty()) return fail(order);
  // Both ends inside the generator's range of each key (its own message, key and range).
  std::string schema_error;
  if (!rod::NetSchema().Validate(NetAtEnd(*this, false), "min_", &schema_error) ||
      !rod::NetSchema().Validate(NetAtEnd(*this, true), "max_", &schema_error)) {
    return fail(schema_error);
  }
  const std::string exponent = ExponentMessage(min_log10_young_modulus, max_log10_young_modulus);
  if (!exponent.empty()) return fail(exponent);
  if (pinnings.empty()) return fail("pinnings: empty (allowed: corners, edges, none)");
  for (size_t i = 0; i < pinnings.size(); ++i) {
    for (size_t k = 0; k < i; ++k) {
      if (pinnings[k] == pinnings[i]) {
        return fail(std::string("pinnings: \"") + rod::NetPinningToString(pinnings[i]) +
                    "\" appears twice");
      }
    }
  }
  return true;
}

std::string NetRanges::Describe() const {
  std::string pinned;
  for (rod::NetPinning pinning : pinnings) {
    pinned += (pinned.empty() ? "" : " or ") + std::string(rod::NetPinningToString(pinning));
  }
  char text[512];
  std::snprintf(text, sizeof(text),
                "net: %d..%d rows x %d..%d columns, spacing U(%g,%g) m, %d..%d segments per "
                "cell, radius U(%g,%g) m, E = 10^U(%g,%g) Pa, pinned %s (uniform), stretch "
                "compliance lbar/(E pi r^2), elastic junctions, rho 1000 kg/m^3",
                min_rows, max_rows, min_columns, max_columns, min_spacing, max_spacing,
                min_segments_per_cell, max_segments_per_cell, min_radius, max_radius,
                min_log10_young_modulus, max_log10_young_modulus, pinned.c_str());
  return text;
}

rod::NetOptions SampleNet(const NetRanges& ranges, std::mt19937& random) {
  auto uniform = [&](double low, double high) {
    return std::uniform_real_distribution<double>(low, high)(random);
  };
  auto integer = [&](int low, int high) { return std::uniform_int_distribution<int>(low, high)(random); };
  rod::NetOptions net;
  net.rows = integer(ranges.min_rows, ranges.max_rows);
  net.columns = integer(ranges.min_columns, ranges.max_columns);
  net.spacing = uniform(ranges.min_spacing, ranges.max_spacing);
  net.segments_per_cell = integer(ranges.min_segments_per_cell, ranges.max_segments_per_cell);
  net.radius = uniform(ranges.min_radius, ranges.max_radius);
  net.young_modulus =
      std::pow(10.0, uniform(ranges.min_log10_young_modulus, ranges.max_log10_young_modulus));
  net.pinned = ranges.pinnings[integer(0, static_cast<int>(ranges.pinnings.size()) - 1)];
  net.density = 1000;
  net.junction = rod::JunctionType::kElastic;
  // The elastic stretch of scenes/net.json's rods (about lbar / (E A); it uses 1e-4 m/N for
  // 8e-5): a net pinned at its corners or edges sags by stretching its rods.
  const double segment_length = net.spacing / net.segments_per_cell;
  net.stretch_compliance =
      segment_length / (net.young_modulus * std::numbers::pi * net.radius * net.radius);
  return net;
}

rod::AssemblySampler NetSampler(const NetRanges& ranges) {
  return [ranges](std::mt19937& random, std::vector<rod::RodDescription>* rods,
                  std::vector<rod::JunctionDescription>* junctions, std::string* error) {
    if (!ranges.IsValid(error)) return false;
    const rod::NetOptions net = SampleNet(ranges, random);
    if (!net.IsValid(error)) return false;
    rods->clear();
    junctions->clear();
    rod::GenerateNet(net, rods, junctions);
    return true;
  };
}

bool AssemblySamplerByName(const std::string& name, rod::AssemblySampler* sampler,
                           std::string* ranges) {
  if (name == "tree") {
    const TreeRanges tree;
    *sampler = TreeSampler(tree);
    *ranges = tree.Describe();
  } else if (name == "net") {
    const NetRanges net;
    *sampler = NetSampler(net);
    *ranges = net.Describe();
  } else {
    return false;
  }
  return true;
}

}  // namespace rodsim
