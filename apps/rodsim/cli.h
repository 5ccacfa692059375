// Command-line helpers shared by the rodsim commands: flag parsing and checked number parsing.
#pragma once

#include <algorithm>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace rodsim {

/// Bad command-line input or scene: main prints the message and exits with status 1.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses "--key value" pairs after the command.
inline std::map<std::string, std::string> ParseFlags(int argc, char** argv, int first,
                                              const std::vector<std::string>& valued,
                                              const std::vector<std::string>& switches) {
  std::map<std::string, std::string> flags;
  for (int i = first; i < argc; ++i) {
    const std::string arg = argv[i];
    if (std::find(switches.begin(), switches.end(), arg) != switches.end()) {
      flags[arg] = "1";
      continue;
    }
    if (std::find(valued.begin(), valued.end(), arg) == valued.end()) {
      throw UsageError("unknown option '" + arg + "' (see rodsim --help)");
    }
    if (i + 1 >= argc) throw UsageError("option " + arg + " needs a value");
    flags[arg] = argv[++i];
  }
  return flags;
}

inline int ParseInt(const std::string& flag, const std::string& text, long long min, long long max) {
  try {
    size_t used = 0;
    const long long value = std::stoll(text, &used);
    if (used == text.size() && value >= min && value <= max) return static_cast<int>(value);
  } catch (const std::exception&) {
  }
  throw UsageError(flag + ": value '" + text + "' is not an integer in [" + std::to_string(min) +
                   ", " + std::to_string(max) + "]");
}

inline double ParseDouble(const std::string& flag, const std::string& text, double min, double max_open) {
  try {
    size_t used = 0;
    const double value = std::stod(text, &used);
    if (used == text.size() && value >= min && value < max_open) return value;
  } catch (const std::exception&) {
  }
  std::ostringstream range;
  range << "[" << min << ", " << max_open << ")";
  throw UsageError(flag + ": value '" + text + "' is not a number in " + range.str());
}

}  // namespace rodsim
