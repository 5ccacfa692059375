// Strict JSON scene parsing (unknown keys, wrong types and out-of-range values are errors that
// name the file, the key path, the value and the allowed range), and the paper's scenarios.
#include "rod/scene.h"

#include "rod/rod_simulator.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace rod {
namespace {

using Json = nlohmann::json;

constexpr double kInf = std::numeric_limits<double>::infinity();

// A numeric range with its text for messages.
struct Range {
  double min = -kInf;
  double max = kInf;
  bool min_open = false;  // min excluded
  bool max_open = false;
  std::string Text() const {
    std::ostringstream out;
    if (min == -kInf && max == kInf) return "any finite number";
    if (max == kInf) {
      out << (min_open ? "> " : ">= ") << min;
    } else if (min == -kInf) {
      out << (max_open ? "< " : "<= ") << max;
    } else {
      out << (min_open ? "(" : "[") << min << ", " << max << (max_open ? ")" : "]");
    }
    return out.str();
  }
  bool Contains(double value) const {
    if (!std::isfinite(value)) return false;
    if (min_open ? !(value > min) : !(value >= min)) return false;
    if (max_open ? !(value < max) : !(value <= max)) return false;
    return true;
  }
};

Range Positive() { return {0, kInf, true, false}; }
Range NonNegative() { return {0, kInf, false, false}; }
Range Between(double min, double max) { return {min, max, false, false}; }
Range HalfOpen(double min, double max) { return {min, max, false, true}; }

std::string TypeName(const Json& value) {
  if (value.is_number_integer() || value.is_number_unsigned()) return "integer";
  if (value.is_number_float()) return "number";
  return value.type_name();
}

// Reads one JSON object under a key path, recording the first error.
class ObjectReader {
 public:
  ObjectReader(const Json& object, std::string path, std::string* error)
      : object_(object), path_(std::move(path)), error_(error) {}

  bool ok() const { return error_->empty(); }

  std::string Key(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }

  // Every key must be in `allowed`.
  bool CheckKeys(const std::vector<std::string>& allowed) {
    if (!ok()) return false;
    const std::set<std::string> known(allowed.begin(), allowed.end());
    for (auto it = object_.begin(); it != object_.end(); ++it) {
      if (known.count(it.key()) == 0) {
        std::string list;
        for (const std::string& name : allowed) list += (list.empty() ? "" : ", ") + name;
        return Fail("key \"" + Key(it.key()) + "\" is unknown (allowed keys: " + list + ")");
      }
    }
    return true;
  }

  bool Has(const std::string& key) const { return object_.contains(key); }

  void Number(const std::string& key, const Range& range, const std::string& unit, double* out) {
    if (!ok() || !Has(key)) return;
    const Json& value = object_.at(key);
    if (!value.is_number()) {
      Fail("key \"" + Key(key) + "\": expected a number" + UnitText(unit) + ", got " +
           TypeName(value) + " " + value.dump());
      return;
    }
    const double number = value.get<double>();
    if (!range.Contains(number)) {
      Fail("key \"" + Key(key) + "\": value " + value.dump() + " is out of range (" +
           range.Text() + UnitText(unit) + ")");
      return;
    }
    *out = number;
  }

  void Integer(const std::string& key, long long min, long long max, int* out) {
    if (!ok() || !Has(key)) return;
    const Json& value = object_.at(key);
    bool integral = value.is_number_integer() || value.is_number_unsigned();
    if (value.is_number_float()) {
      const double number = value.get<double>();
      integral = std::isfinite(number) && std::floor(number) == number;
    }
    if (!integral) {
      Fail("key \"" + Key(key) + "\": expected an integer, got " + TypeName(value) + " " +
           value.dump());
      return;
    }
    const double number = value.get<double>();
    if (number < static_cast<double>(min) || number > static_cast<double>(max)) {
      Fail("key \"" + Key(key) + "\": value " + value.dump() + " is out of range ([" +
           std::to_string(min) + ", " + std::to_string(max) + "])");
      return;
    }
    *out = static_cast<int>(number);
  }

  void Boolean(const std::string& key, bool* out) {
    if (!ok() || !Has(key)) return;
    const Json& value = object_.at(key);
    if (!value.is_boolean()) {
      Fail("key \"" + Key(key) + "\": expected true or false, got " + TypeName(value) + " " +
           value.dump());
      return;
    }
    *out = value.get<bool>();
  }

  void String(const std::string& key, std::string* out) {
    if (!ok() || !Has(key)) return;
    const Json& value = object_.at(key);
    if (!value.is_string()) {
      Fail("key \"" + Key(key) + "\": expected a string, got " + TypeName(value) + " " +
           value.dump());
      return;
    }
    *out = value.get<std::string>();
  }

  // A string from a fixed set of choices, converted by `parse`.
  template <typename T, typename Parse>
  void Choice(const std::string& key, const std::string& choices, Parse parse, T* out) {
    std::string text;
    if (!ok() || !Has(key)) return;
    String(key, &text);
    if (!ok()) return;
    T parsed;
    if (!parse(text, &parsed)) {
      Fail("key \"" + Key(key) + "\": value \"" + text + "\" is not allowed (allowed: " +
           choices + ")");
      return;
    }
    *out = parsed;
  }

  void Vector(const std::string& key, const std::string& unit, Vector3* out) {
    if (!ok() || !Has(key)) return;
    const Json& value = object_.at(key);
    if (!value.is_array() || value.size() != 3 || !value[0].is_number() ||
        !value[1].is_number() || !value[2].is_number()) {
      Fail("key \"" + Key(key) + "\": expected an array of 3 numbers" + UnitText(unit) +
           ", got " + value.dump());
      return;
    }
    Vector3 vector(value[0].get<double>(), value[1].get<double>(), value[2].get<double>());
    if (!vector.allFinite()) {
      Fail("key \"" + Key(key) + "\": values must be finite");
      return;
    }
    *out = vector;
  }

  // A nested object; returns nullptr (and records an error) if the value is not an object.
  const Json* Object(const std::string& key) {
    if (!ok() || !Has(key)) return nullptr;
    const Json& value = object_.at(key);
    if (!value.is_object()) {
      Fail("key \"" + Key(key) + "\": expected an object, got " + TypeName(value));
      return nullptr;
    }
    return &value;
  }

  const Json* Array(const std::string& key) {
    if (!ok() || !Has(key)) return nullptr;
    const Json& value = object_.at(key);
    if (!value.is_array()) {
      Fail("key \"" + Key(key) + "\": expected an array, got " + TypeName(value));
      return nullptr;
    }
    return &value;
  }

  bool Fail(const std::string& message) {
    if (error_->empty()) *error_ = message;
    return false;
  }

 private:
  static std::string UnitText(const std::string& unit) { return unit.empty() ? "" : " " + unit; }

  const Json& object_;
  std::string path_;
  std::string* error_;
};

bool ParseRod(const Json& json, const std::string& path, RodDescription* rod, std::string* error) {
  if (!json.is_object()) {
    *error = "key \"" + path + "\": expected an object, got " + TypeName(json);
    return false;
  }
  ObjectReader reader(json, path, error);
  RodShape shape = RodShape::kStraight;
  reader.Choice("shape", "straight, helix", ParseRodShape, &shape);
  if (!reader.ok()) return false;
  *rod = shape == RodShape::kStraight ? PaperBendingRod() : PaperHelix();
  std::vector<std::string> keys = {"shape", "segments", "radius", "density", "young_modulus",
                                   "torsion_modulus", "origin", "direction", "fixed", "velocity",
                                   "stretch_compliance"};
  if (shape == RodShape::kStraight) {
    keys.insert(keys.end(), {"length", "angle_deg"});
  } else {
    keys.insert(keys.end(), {"helix_radius", "helix_height", "windings"});
  }
  if (!reader.CheckKeys(keys)) return false;
  reader.Integer("segments", 1, 10'000'000, &rod->num_segments);
  reader.Number("radius", Positive(), "m", &rod->radius);
  reader.Number("density", Positive(), "kg/m^3", &rod->density);
  reader.Number("young_modulus", Positive(), "Pa", &rod->young_modulus);
  reader.Number("torsion_modulus", Positive(), "Pa", &rod->torsion_modulus);
  reader.Vector("origin", "m", &rod->origin);
  reader.Vector("direction", "", &rod->direction);
  if (reader.ok() && rod->direction.norm() < 1e-12) {
    return reader.Fail("key \"" + reader.Key("direction") + "\": must not be the zero vector");
  }
  reader.Choice("fixed", "first, last, both, none", ParseFixedEnds, &rod->fixed);
  reader.Vector("velocity", "m/s", &rod->velocity);
  reader.Number("stretch_compliance", NonNegative(), "m/N", &rod->stretch_compliance);
  reader.Number("length", Positive(), "m", &rod->length);
  reader.Number("angle_deg", Between(-90, 90), "degrees", &rod->angle_deg);
  reader.Number("helix_radius", Positive(), "m", &rod->helix_radius);
  reader.Number("helix_height", NonNegative(), "m", &rod->helix_height);
  reader.Number("windings", Positive(), "", &rod->windings);
  if (!reader.ok()) return false;
  std::string message;
  if (!rod->IsValid(&message)) return reader.Fail(path + "." + message);
  return true;
}

bool ParseCeresOptions(const Json& json, RodCeresSolverOptions* ceres, std::string* error) {
  ObjectReader reader(json, "solver.ceres", error);
  if (!reader.CheckKeys({"trust_region", "linear_solver", "max_iterations", "function_tolerance"})) {
    return false;
  }
  // The names are checked, with the allowed ones listed, by ProjectionSolverOptions::IsValid.
  RodCeresSolverOptions parsed = *ceres;
  reader.String("trust_region", &parsed.trust_region);
  reader.String("linear_solver", &parsed.linear_solver);
  reader.Integer("max_iterations", 1, 1'000'000, &parsed.max_iterations);
  reader.Number("function_tolerance", {0, 1, true, true}, "", &parsed.function_tolerance);
  if (!reader.ok()) return false;
  *ceres = parsed;
  return true;
}

bool ParseSolver(const Json& json, ProjectionSolverOptions* solver, std::string* error) {
  ObjectReader reader(json, "solver", error);
  if (!reader.CheckKeys({"type", "preconditioner", "relative_tolerance", "max_iterations",
                         "outer_iterations", "stopping", "constraint_tolerance", "operator",
                         "eisenstat_walker_gamma", "eisenstat_walker_max_forcing", "start",
                         "ceres"})) {
    return false;
  }
  reader.Choice("type", "cg, gauss_seidel, cholmod, direct, xpbd_gauss_seidel, ceres",
                ParseProjectionSolverType, &solver->type);
  reader.Choice("preconditioner", "none, jacobi, block_jacobi, incomplete_cholesky",
                warmstart::ParsePreconditionerType, &solver->preconditioner);
  reader.Number("relative_tolerance", HalfOpen(0, 1), "", &solver->inner.relative_tolerance);
  reader.Integer("max_iterations", 1, 100'000'000, &solver->inner.max_num_iterations);
  reader.Integer("outer_iterations", 1, 1000, &solver->outer.max_num_outer_iterations);
  reader.Choice("stopping", "per_system, per_step, eisenstat_walker",
                warmstart::ParseStoppingPolicy, &solver->inner.policy);
  reader.Number("constraint_tolerance", NonNegative(), "", &solver->outer.violation_tolerance);
  reader.Choice("operator", "assembled, blocks, matrix_free", ParseOperatorForm,
                &solver->operator_form);
  reader.Number("eisenstat_walker_gamma", {0, 1, true, false}, "",
                &solver->inner.eisenstat_walker_gamma);
  reader.Choice("start",
                "inertial, previous, extrapolation, previous_correction, predicted_correction",
                ParseRodCeresStart, &solver->ceres.start);
  reader.Number("eisenstat_walker_max_forcing", {0, 1, true, true}, "",
                &solver->inner.eisenstat_walker_max_forcing);
  if (const Json* ceres = reader.Object("ceres")) {
    if (!ParseCeresOptions(*ceres, &solver->ceres, error)) return false;
  }
  if (!reader.ok()) return false;
  std::string message;
  if (!solver->IsValid(&message)) return reader.Fail(message);
  return true;
}

bool ParseWarmStart(const Json& json, warmstart::ClassicalWarmStartOptions* warm_start,
                    std::string* error) {
  ObjectReader reader(json, "warm_start", error);
  if (!reader.CheckKeys({"type", "extrapolation_order", "projection_num_vectors",
                         "energy_optimal_scaling"})) {
    return false;
  }
  reader.Choice("type", "zero, previous, extrapolation, projection", warmstart::ParseWarmStartType,
                &warm_start->type);
  reader.Integer("extrapolation_order", 1, 2, &warm_start->extrapolation_order);
  reader.Integer("projection_num_vectors", 1, 64, &warm_start->projection_num_vectors);
  reader.Boolean("energy_optimal_scaling", &warm_start->safeguard.energy_optimal_scaling);
  if (!reader.ok()) return false;
  std::string message;
  if (!warm_start->IsValid(&message)) return reader.Fail("warm_start: " + message);
  return true;
}

Json ToJson(const Vector3& v) { return Json::array({v.x(), v.y(), v.z()}); }

bool ParseGround(const Json& json, GroundOptions* ground, std::string* error) {
  ObjectReader reader(json, "ground", error);
  if (!reader.CheckKeys({"height", "normal", "friction", "restitution", "thickness_margin"})) {
    return false;
  }
  reader.Number("height", {}, "m", &ground->height);
  reader.Vector("normal", "", &ground->normal);
  reader.Number("friction", NonNegative(), "", &ground->friction);
  reader.Number("restitution", Between(0, 1), "", &ground->restitution);
  reader.Number("thickness_margin", NonNegative(), "m", &ground->thickness_margin);
  if (!reader.ok()) return false;
  std::string message;
  if (!ground->IsValid(&message)) return reader.Fail(message);
  return true;
}

bool ParseRodContacts(const Json& json, RodContactOptions* contacts, std::string* error) {
  ObjectReader reader(json, "rod_contacts", error);
  if (!reader.CheckKeys({"friction", "thickness_margin", "sweeps"})) return false;
  reader.Number("friction", NonNegative(), "", &contacts->friction);
  reader.Number("thickness_margin", NonNegative(), "m", &contacts->thickness_margin);
  reader.Integer("sweeps", 1, 100, &contacts->num_sweeps);
  if (!reader.ok()) return false;
  std::string message;
  if (!contacts->IsValid(&message)) return reader.Fail(message);
  return true;
}

}  // namespace

bool ParseScene(const Json& json, const std::string& source, Scene* scene, std::string* error) {
  std::string message;
  auto fail = [&]() {
    if (error != nullptr) *error = source + ": " + message;
    return false;
  };
  if (!json.is_object()) {
    message = "the scene must be a JSON object, got " + TypeName(json);
    return fail();
  }
  Scene parsed;
  parsed.source = source;
  ObjectReader reader(json, "", &message);
  if (!reader.CheckKeys({"description", "time_step", "steps", "gravity", "damping",
                         "external_forces", "solver", "warm_start", "rods", "ground",
                         "rod_contacts"})) {
    return fail();
  }
  reader.String("description", &parsed.description);
  reader.Number("time_step", Positive(), "s", &parsed.simulator.time_step_in_seconds);
  reader.Integer("steps", 0, 100'000'000, &parsed.num_steps);
  reader.Vector("gravity", "m/s^2", &parsed.effects.gravity);
  if (const Json* damping = reader.Object("damping")) {
    ObjectReader damping_reader(*damping, "damping", &message);
    if (damping_reader.CheckKeys({"linear", "angular"})) {
      damping_reader.Number("linear", NonNegative(), "1/s", &parsed.effects.linear_damping);
      damping_reader.Number("angular", NonNegative(), "1/s", &parsed.effects.angular_damping);
    }
  }
  if (const Json* solver = reader.Object("solver")) {
    if (message.empty()) ParseSolver(*solver, &parsed.simulator.solver, &message);
  }
  if (const Json* warm_start = reader.Object("warm_start")) {
    if (message.empty()) ParseWarmStart(*warm_start, &parsed.simulator.warm_start, &message);
  }
  if (const Json* ground = reader.Object("ground")) {
    if (message.empty()) ParseGround(*ground, &parsed.ground.emplace(), &message);
  }
  if (const Json* contacts = reader.Object("rod_contacts")) {
    if (message.empty()) ParseRodContacts(*contacts, &parsed.rod_contacts.emplace(), &message);
  }
  if (!message.empty()) return fail();
  const Json* rods = reader.Array("rods");
  if (!message.empty()) return fail();
  if (rods == nullptr || rods->empty()) {
    message = "key \"rods\": at least one rod is required";
    return fail();
  }
  for (size_t r = 0; r < rods->size(); ++r) {
    RodDescription rod;
    if (!ParseRod((*rods)[r], "rods[" + std::to_string(r) + "]", &rod, &message)) return fail();
    parsed.rods.push_back(rod);
  }
  if (const Json* forces = reader.Array("external_forces")) {
    for (size_t f = 0; f < forces->size() && message.empty(); ++f) {
      const std::string path = "external_forces[" + std::to_string(f) + "]";
      if (!(*forces)[f].is_object()) {
        message = "key \"" + path + "\": expected an object";
        break;
      }
      ObjectReader force_reader((*forces)[f], path, &message);
      if (!force_reader.CheckKeys({"rod", "segment", "force", "torque"})) break;
      ExternalForce force;
      force_reader.Integer("rod", 0, static_cast<long long>(parsed.rods.size()) - 1, &force.rod);
      if (!message.empty()) break;
      const int n = parsed.rods[force.rod].num_segments;
      force_reader.Integer("segment", -n, n - 1, &force.segment);
      force_reader.Vector("force", "N", &force.force);
      force_reader.Vector("torque", "N m", &force.torque);
      parsed.effects.external_forces.push_back(force);
    }
  }
  if (!message.empty()) return fail();
  if (!CheckSimulatorOptions(parsed.simulator, &message)) return fail();
  *scene = std::move(parsed);
  return true;
}

// Builds the DOM like nlohmann's own parser but records the parse error's message instead of
// throwing (library code does not throw; docs/STYLE: only main catches).
class ErrorRecordingSax {
 public:
  explicit ErrorRecordingSax(Json* result) : dom_(*result, /*allow_exceptions=*/false) {}
  bool null() { return dom_.null(); }
  bool boolean(bool value) { return dom_.boolean(value); }
  bool number_integer(Json::number_integer_t value) { return dom_.number_integer(value); }
  bool number_unsigned(Json::number_unsigned_t value) { return dom_.number_unsigned(value); }
  bool number_float(Json::number_float_t value, const std::string& text) {
    return dom_.number_float(value, text);
  }
  bool string(std::string& value) { return dom_.string(value); }
  bool binary(Json::binary_t& value) { return dom_.binary(value); }
  bool start_object(std::size_t size) { return dom_.start_object(size); }
  bool key(std::string& value) { return dom_.key(value); }
  bool end_object() { return dom_.end_object(); }
  bool start_array(std::size_t size) { return dom_.start_array(size); }
  bool end_array() { return dom_.end_array(); }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception& error) {
    message = error.what();
    return false;
  }
  std::string message;

 private:
  nlohmann::detail::json_sax_dom_parser<Json> dom_;
};

bool LoadSceneFile(const std::string& path, Scene* scene, std::string* error) {
  std::ifstream file(path);
  if (!file) {
    if (error != nullptr) *error = path + ": cannot open the scene file";
    return false;
  }
  Json json;
  ErrorRecordingSax sax(&json);
  const bool parsed = Json::sax_parse(file, &sax, nlohmann::json::input_format_t::json,
                                      /*strict=*/true, /*ignore_comments=*/true);
  if (!parsed || !sax.message.empty()) {
    if (error != nullptr) *error = path + ": malformed JSON: " + sax.message;
    return false;
  }
  return ParseScene(json, path, scene, error);
}

Json SceneToJson(const Scene& scene) {
  Json json;
  if (!scene.description.empty()) json["description"] = scene.description;
  json["time_step"] = scene.simulator.time_step_in_seconds;
  json["steps"] = scene.num_steps;
  json["gravity"] = ToJson(scene.effects.gravity);
  json["damping"] = {{"linear", scene.effects.linear_damping},
                     {"angular", scene.effects.angular_damping}};
  const ProjectionSolverOptions& solver = scene.simulator.solver;
  json["solver"] = {
      {"type", ProjectionSolverTypeToString(solver.type)},
      {"preconditioner", warmstart::PreconditionerTypeToString(solver.preconditioner)},
      {"relative_tolerance", solver.inner.relative_tolerance},
      {"max_iterations", solver.inner.max_num_iterations},
      {"outer_iterations", solver.outer.max_num_outer_iterations},
      {"stopping", warmstart::StoppingPolicyToString(solver.inner.policy)},
      {"constraint_tolerance", solver.outer.violation_tolerance},
      {"operator", OperatorFormToString(solver.operator_form)},
      {"eisenstat_walker_gamma", solver.inner.eisenstat_walker_gamma},
      {"eisenstat_walker_max_forcing", solver.inner.eisenstat_walker_max_forcing},
      {"start", RodCeresStartToString(solver.ceres.start)},
      {"ceres", {{"trust_region", solver.ceres.trust_region},
                 {"linear_solver", solver.ceres.linear_solver},
                 {"max_iterations", solver.ceres.max_iterations},
                 {"function_tolerance", solver.ceres.function_tolerance}}}};
  const warmstart::ClassicalWarmStartOptions& warm_start = scene.simulator.warm_start;
  json["warm_start"] = {{"type", warmstart::WarmStartTypeToString(warm_start.type)},
                        {"extrapolation_order", warm_start.extrapolation_order},
                        {"projection_num_vectors", warm_start.projection_num_vectors},
                        {"energy_optimal_scaling", warm_start.safeguard.energy_optimal_scaling}};
  json["rods"] = Json::array();
  for (const RodDescription& rod : scene.rods) {
    Json r = {{"shape", RodShapeToString(rod.shape)},
              {"segments", rod.num_segments},
              {"radius", rod.radius},
              {"density", rod.density},
              {"young_modulus", rod.young_modulus},
              {"origin", ToJson(rod.origin)},
              {"direction", ToJson(rod.direction)},
              {"fixed", FixedEndsToString(rod.fixed)},
              {"velocity", ToJson(rod.velocity)},
              {"stretch_compliance", rod.stretch_compliance}};
    if (rod.torsion_modulus > 0) r["torsion_modulus"] = rod.torsion_modulus;
    if (rod.shape == RodShape::kStraight) {
      r["length"] = rod.length;
      r["angle_deg"] = rod.angle_deg;
    } else {
      r["helix_radius"] = rod.helix_radius;
      r["helix_height"] = rod.helix_height;
      r["windings"] = rod.windings;
    }
    json["rods"].push_back(r);
  }
  if (scene.ground) {
    json["ground"] = {{"height", scene.ground->height},
                      {"normal", ToJson(scene.ground->normal)},
                      {"friction", scene.ground->friction},
                      {"restitution", scene.ground->restitution},
                      {"thickness_margin", scene.ground->thickness_margin}};
  }
  if (scene.rod_contacts) {
    json["rod_contacts"] = {{"friction", scene.rod_contacts->friction},
                            {"thickness_margin", scene.rod_contacts->thickness_margin},
                            {"sweeps", scene.rod_contacts->num_sweeps}};
  }
  if (!scene.effects.external_forces.empty()) {
    json["external_forces"] = Json::array();
    for (const ExternalForce& force : scene.effects.external_forces) {
      json["external_forces"].push_back({{"rod", force.rod},
                                         {"segment", force.segment},
                                         {"force", ToJson(force.force)},
                                         {"torque", ToJson(force.torque)}});
    }
  }
  return json;
}

}  // namespace rod
