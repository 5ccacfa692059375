// Range texts and the shared message shapes of declared options (see option_schema.h).
#include "warmstart/option_schema.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace warmstart {

std::string NumberRange::Text() const {
  const bool no_min = std::isinf(min) && min < 0;
  const bool no_max = std::isinf(max) && max > 0;
  if (no_min && no_max) return "any finite number";
  if (no_max) return (min_open ? "> " : ">= ") + FormatNumber(min);
  if (no_min) return (max_open ? "< " : "<= ") + FormatNumber(max);
  return std::string(min_open ? "(" : "[") + FormatNumber(min) + ", " + FormatNumber(max) +
         (max_open ? ")" : "]");
}

bool NumberRange::Contains(double value) const {
  if (!std::isfinite(value)) return false;
  if (min_open ? !(value > min) : !(value >= min)) return false;
  if (max_open ? !(value < max) : !(value <= max)) return false;
  return true;
}

std::string FormatNumber(double value) {
  char buffer[32];
  // Whole numbers as integers (1000, not 1e+03); others as the shortest of %.1g .. %.17g that
  // reads back as the same double.
  if (std::isfinite(value) && std::abs(value) < 1e15 && value == std::floor(value)) {
    std::snprintf(buffer, sizeof(buffer), "%.0f", value);
    return buffer;
  }
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(buffer, sizeof(buffer), "%.*g", digits, value);
    if (std::strtod(buffer, nullptr) == value) break;
  }
  return buffer;
}

std::string JoinChoices(const std::vector<std::string>& choices) {
  std::string text;
  for (const std::string& choice : choices) text += (text.empty() ? "" : ", ") + choice;
  return text;
}

std::string OutOfRangeMessage(const std::string& key, const std::string& value,
                              const std::string& allowed) {
  return key + ": value " + value + " is out of range (" + allowed + ")";
}

std::string NotAllowedMessage(const std::string& key, const std::string& value,
                              const std::vector<std::string>& choices) {
  return key + ": value \"" + value + "\" is not allowed (allowed: " + JoinChoices(choices) + ")";
}

}  // namespace warmstart
