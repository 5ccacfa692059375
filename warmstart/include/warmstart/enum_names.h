// Reading an enum value from its name (options from scene files and command lines): one loop over
// the values and their ToString, instead of a hand-written parser per enum.
#pragma once

#include <initializer_list>
#include <string>

namespace warmstart {

/// Sets *out to the value in `values` whose to_string(value) equals `name`; false if none does
/// (*out untouched).
template <typename Enum>
bool ParseEnumName(const std::string& name, std::initializer_list<Enum> values,
                   const char* (*to_string)(Enum), Enum* out) {
  for (Enum value : values) {
    if (name == to_string(value)) {
      *out = value;
      return true;
    }
  }
  return false;
}

}  // namespace warmstart
