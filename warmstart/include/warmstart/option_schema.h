// Options declared once: each field of an options struct with its key, unit, range or choices and
// the condition under which it matters, so that validation, scene files, command lines, usage
// texts and JSON output all read the same declaration instead of repeating names and ranges.
//
// Design note. An OptionSchema<Options> is a list of fields; a field reaches its member through a
// plain accessor function (a non-capturing lambda returning a reference), so sub-structs are no
// obstacle. A field may be conditional (When): it is validated only when the condition holds,
// e.g. a solver's options only when that solver is selected. Every rejection has one shape:
//   <key>: value <value> is out of range (<range> <unit>)
//   <key>: value "<value>" is not allowed (allowed: <choice>, <choice>, ...)
// where <key> carries the caller's prefix (a scene path such as "solver.", or a flag name).
// The schema knows no file format: readers (the rod scene's JSON reader) walk fields().
#pragma once

#include <functional>
#include <initializer_list>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

namespace warmstart {

/// A numeric range with open or closed ends; infinite ends mean unbounded.
struct NumberRange {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false;  ///< min excluded
  bool max_open = false;  ///< max excluded
  /// "any finite number", "> 0", ">= 0", "[0, 1)", ...
  std::string Text() const;
  /// Finite and inside the range.
  bool Contains(double value) const;
  static NumberRange Any() { return {}; }
  static NumberRange Positive() { return {0, std::numeric_limits<double>::infinity(), true, false}; }
  static NumberRange NonNegative() { return {0, std::numeric_limits<double>::infinity()}; }
  static NumberRange Closed(double min, double max) { return {min, max, false, false}; }
  static NumberRange HalfOpen(double min, double max) { return {min, max, false, true}; }
  static NumberRange Open(double min, double max) { return {min, max, true, true}; }
  static NumberRange OpenClosed(double min, double max) { return {min, max, true, false}; }
};

/// The shared message shapes.
std::string OutOfRangeMessage(const std::string& key, const std::string& value,
                              const std::string& allowed);
std::string NotAllowedMessage(const std::string& key, const std::string& value,
                              const std::vector<std::string>& choices);
/// "a, b, c".
std::string JoinChoices(const std::vector<std::string>& choices);
/// The names of enum values through their ToString.
template <typename Enum>
std::vector<std::string> EnumNames(const std::vector<Enum>& values,
                                   const char* (*to_string)(Enum)) {
  std::vector<std::string> names;
  for (Enum value : values) names.push_back(to_string(value));
  return names;
}
/// A number as the messages print it (shortest round trip: 1e-06, 0.5, 3).
std::string FormatNumber(double value);

enum class OptionKind { kNumber, kInteger, kBoolean, kChoice, kVector3 };

template <typename Options>
class OptionSchema {
 public:
  struct Field {
    std::string key;
    OptionKind kind = OptionKind::kNumber;
    std::string unit;  ///< "m", "Pa", "s", ... (empty: none)
    std::string help;
    NumberRange range;                 ///< kNumber and kInteger
    std::vector<std::string> choices;  ///< kChoice
    std::vector<std::string> internal_choices;  ///< kChoice: valid in code, not selectable
    std::function<bool(const Options&)> applies;  ///< null: always
    std::string condition_text;  ///< when `applies` holds, in words (e.g. "shape helix")
    std::function<double(const Options&)> get_number;
    std::function<void(Options*, double)> set_number;
    std::function<bool(const Options&)> get_boolean;
    std::function<void(Options*, bool)> set_boolean;
    std::function<std::string(const Options&)> get_choice;
    std::function<bool(Options*, const std::string&)> set_choice;  ///< false: not a choice
    std::function<Eigen::Vector3d(const Options&)> get_vector;
    std::function<void(Options*, const Eigen::Vector3d&)> set_vector;

    bool AppliesTo(const Options& options) const { return !applies || applies(options); }
    /// The allowed values as the messages say them.
    std::string AllowedText() const {
      if (kind == OptionKind::kChoice) return JoinChoices(choices);
      if (kind == OptionKind::kBoolean) return "true, false";
      if (kind == OptionKind::kVector3) return unit.empty() ? "3 finite numbers" : "3 finite numbers in " + unit;
      std::string text = range.Text();
      if (kind == OptionKind::kInteger) text += ", an integer";
      return unit.empty() ? text : text + " " + unit;
    }
    /// The current value as text.
    std::string ValueText(const Options& options) const {
      switch (kind) {
        case OptionKind::kNumber: return FormatNumber(get_number(options));
        case OptionKind::kInteger: return std::to_string(static_cast<long long>(get_number(options)));
        case OptionKind::kBoolean: return get_boolean(options) ? "true" : "false";
        case OptionKind::kChoice: return get_choice(options);
        case OptionKind::kVector3: {
          const Eigen::Vector3d v = get_vector(options);
          return "[" + FormatNumber(v.x()) + ", " + FormatNumber(v.y()) + ", " + FormatNumber(v.z()) + "]";
        }
      }
      return {};
    }
  };

  /// A floating-point field.
  OptionSchema& Number(std::string key, NumberRange range, std::string unit,
                       double& (*member)(Options&), std::string help = {}) {
    Field field = MakeField(std::move(key), OptionKind::kNumber, std::move(unit), std::move(help));
    field.range = range;
    field.get_number = [member](const Options& o) { return member(const_cast<Options&>(o)); };
    field.set_number = [member](Options* o, double value) { member(*o) = value; };
    fields_.push_back(std::move(field));
    return *this;
  }
  /// An integer field in [min, max].
  OptionSchema& Integer(std::string key, long long min, long long max, int& (*member)(Options&),
                        std::string help = {}) {
    Field field = MakeField(std::move(key), OptionKind::kInteger, {}, std::move(help));
    field.range = NumberRange::Closed(static_cast<double>(min), static_cast<double>(max));
    field.get_number = [member](const Options& o) { return member(const_cast<Options&>(o)); };
    field.set_number = [member](Options* o, double value) {
      member(*o) = static_cast<int>(value);
    };
    fields_.push_back(std::move(field));
    return *this;
  }
  OptionSchema& Boolean(std::string key, bool& (*member)(Options&), std::string help = {}) {
    Field field = MakeField(std::move(key), OptionKind::kBoolean, {}, std::move(help));
    field.get_boolean = [member](const Options& o) { return member(const_cast<Options&>(o)); };
    field.set_boolean = [member](Options* o, bool value) { member(*o) = value; };
    fields_.push_back(std::move(field));
    return *this;
  }
  /// A 3-vector field (finite components).
  OptionSchema& Vector3(std::string key, std::string unit, Eigen::Vector3d& (*member)(Options&),
                        std::string help = {}) {
    Field field = MakeField(std::move(key), OptionKind::kVector3, std::move(unit), std::move(help));
    field.get_vector = [member](const Options& o) { return member(const_cast<Options&>(o)); };
    field.set_vector = [member](Options* o, const Eigen::Vector3d& v) { member(*o) = v; };
    fields_.push_back(std::move(field));
    return *this;
  }
  /// An enum field: the choices are the names of `values` (their ToString). `internal` are
  /// values that options set in code may hold (Validate accepts them) but that files and
  /// command lines cannot choose (e.g. a mode only a study uses).
  template <typename Enum>
  OptionSchema& Choice(std::string key, std::vector<Enum> values, const char* (*to_string)(Enum),
                       Enum& (*member)(Options&), std::string help = {},
                       const std::vector<Enum>& internal = {}) {
    Field field = MakeField(std::move(key), OptionKind::kChoice, {}, std::move(help));
    field.choices = EnumNames(values, to_string);
    field.internal_choices = EnumNames(internal, to_string);
    field.get_choice = [member, to_string](const Options& o) {
      return std::string(to_string(member(const_cast<Options&>(o))));
    };
    field.set_choice = [member, to_string, values](Options* o, const std::string& name) {
      for (Enum value : values) {
        if (name == to_string(value)) {
          member(*o) = value;
          return true;
        }
      }
      return false;
    };
    fields_.push_back(std::move(field));
    return *this;
  }
  /// A string field restricted to `names`.
  OptionSchema& Name(std::string key, std::vector<std::string> names,
                     std::string& (*member)(Options&), std::string help = {}) {
    Field field = MakeField(std::move(key), OptionKind::kChoice, {}, std::move(help));
    field.choices = names;
    field.get_choice = [member](const Options& o) { return member(const_cast<Options&>(o)); };
    field.set_choice = [member, names](Options* o, const std::string& name) {
      for (const std::string& allowed : names) {
        if (name == allowed) {
          member(*o) = name;
          return true;
        }
      }
      return false;
    };
    fields_.push_back(std::move(field));
    return *this;
  }
  /// Declares the fields of a sub-struct's schema as fields of this one, reached through
  /// `member`, with their keys; `condition` (optional) applies to all of them on top of their own.
  template <typename Sub>
  OptionSchema& Include(const OptionSchema<Sub>& sub,
                        std::type_identity_t<Sub& (*)(Options&)> member,
                        std::function<bool(const Options&)> condition = nullptr) {
    for (const auto& inner : sub.fields()) {
      Field field = MakeField(inner.key, inner.kind, inner.unit, inner.help);
      field.condition_text = inner.condition_text;
      field.range = inner.range;
      field.choices = inner.choices;
      field.internal_choices = inner.internal_choices;
      auto of = [member](const Options& o) -> const Sub& { return member(const_cast<Options&>(o)); };
      field.applies = [condition, inner_applies = inner.applies, of](const Options& o) {
        return (!condition || condition(o)) && (!inner_applies || inner_applies(of(o)));
      };
      if (inner.get_number) {
        field.get_number = [get = inner.get_number, of](const Options& o) { return get(of(o)); };
        field.set_number = [set = inner.set_number, member](Options* o, double v) {
          set(&member(*o), v);
        };
      }
      if (inner.get_boolean) {
        field.get_boolean = [get = inner.get_boolean, of](const Options& o) { return get(of(o)); };
        field.set_boolean = [set = inner.set_boolean, member](Options* o, bool v) {
          set(&member(*o), v);
        };
      }
      if (inner.get_choice) {
        field.get_choice = [get = inner.get_choice, of](const Options& o) { return get(of(o)); };
        field.set_choice = [set = inner.set_choice, member](Options* o, const std::string& v) {
          return set(&member(*o), v);
        };
      }
      if (inner.get_vector) {
        field.get_vector = [get = inner.get_vector, of](const Options& o) { return get(of(o)); };
        field.set_vector = [set = inner.set_vector, member](Options* o, const Eigen::Vector3d& v) {
          set(&member(*o), v);
        };
      }
      fields_.push_back(std::move(field));
    }
    return *this;
  }
  /// Makes the last declared field conditional: validated (and written) only when `condition`;
  /// `text` says when in words, for messages and docs (e.g. "shape helix").
  OptionSchema& When(std::function<bool(const Options&)> condition, std::string text = {}) {
    fields_.back().applies = std::move(condition);
    fields_.back().condition_text = std::move(text);
    return *this;
  }

  const std::vector<Field>& fields() const { return fields_; }
  const Field* Find(const std::string& key) const {
    for (const Field& field : fields_) {
      if (field.key == key) return &field;
    }
    return nullptr;
  }
  std::vector<std::string> Keys() const {
    std::vector<std::string> keys;
    for (const Field& field : fields_) keys.push_back(field.key);
    return keys;
  }

  /// Checks every field that applies; false with the first problem in *error, the key prefixed
  /// by `prefix` (e.g. "solver.").
  bool Validate(const Options& options, const std::string& prefix, std::string* error) const {
    for (const Field& field : fields_) {
      if (!field.AppliesTo(options)) continue;
      if (field.kind == OptionKind::kNumber || field.kind == OptionKind::kInteger) {
        const double value = field.get_number(options);
        if (!field.range.Contains(value)) {
          if (error != nullptr) {
            *error = OutOfRangeMessage(prefix + field.key, field.ValueText(options),
                                       field.AllowedText());
          }
          return false;
        }
      } else if (field.kind == OptionKind::kVector3) {
        if (!field.get_vector(options).allFinite()) {
          if (error != nullptr) {
            *error = OutOfRangeMessage(prefix + field.key, field.ValueText(options),
                                       field.AllowedText());
          }
          return false;
        }
      } else if (field.kind == OptionKind::kChoice) {
        const std::string value = field.get_choice(options);
        bool known = false;
        for (const std::string& choice : field.choices) known = known || choice == value;
        for (const std::string& choice : field.internal_choices) known = known || choice == value;
        if (!known) {
          if (error != nullptr) *error = NotAllowedMessage(prefix + field.key, value, field.choices);
          return false;
        }
      }
    }
    return true;
  }

  /// Sets field `key` from text (a command line), checking its type and range; `name` is what
  /// the message calls it (e.g. "--tolerance"). False with *error, *options unchanged.
  bool SetFromText(const std::string& key, const std::string& text, const std::string& name,
                   Options* options, std::string* error) const {
    const Field* field = Find(key);
    if (field == nullptr) {
      if (error != nullptr) *error = name + ": no option \"" + key + "\"";
      return false;
    }
    Options changed = *options;
    switch (field->kind) {
      case OptionKind::kNumber:
      case OptionKind::kInteger: {
        std::istringstream in(text);
        double value = 0;
        in >> value;
        const bool parsed = !in.fail() && in.eof();
        const bool integral = field->kind != OptionKind::kInteger ||
                              (parsed && value == static_cast<double>(static_cast<long long>(value)));
        if (!parsed || !integral || !field->range.Contains(value)) {
          if (error != nullptr) *error = OutOfRangeMessage(name, "'" + text + "'", field->AllowedText());
          return false;
        }
        field->set_number(&changed, value);
        break;
      }
      case OptionKind::kBoolean:
        if (text != "true" && text != "false") {
          if (error != nullptr) *error = NotAllowedMessage(name, text, {"true", "false"});
          return false;
        }
        field->set_boolean(&changed, text == "true");
        break;
      case OptionKind::kChoice:
        if (!field->set_choice(&changed, text)) {
          if (error != nullptr) *error = NotAllowedMessage(name, text, field->choices);
          return false;
        }
        break;
      case OptionKind::kVector3:
        if (error != nullptr) *error = name + ": a vector cannot be set from one value";
        return false;
    }
    *options = changed;
    return true;
  }

 private:
  static Field MakeField(std::string key, OptionKind kind, std::string unit, std::string help) {
    Field field;
    field.key = std::move(key);
    field.kind = kind;
    field.unit = std::move(unit);
    field.help = std::move(help);
    return field;
  }

  std::vector<Field> fields_;
};

}  // namespace warmstart
