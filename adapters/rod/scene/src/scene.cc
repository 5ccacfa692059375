// Strict JSON scene parsing over the declared option schemas: every key, type, range and choice
// comes from the schema of the options it fills (warmstart's OptionSchema), so the scene reader,
// the validation, SceneToJson and rodsim's flags all read one declaration. Messages name the
// file, the key path (e.g. rods[1].radius), the value and what is allowed.
#include "rod/scene.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>

#include "rod/assembly_generators.h"
#include "rod/rod_simulator.h"

namespace rod {
namespace {

using Json = nlohmann::json;

std::string TypeName(const Json& value) {
  if (value.is_number_integer() || value.is_number_unsigned()) return "integer";
  if (value.is_number_float()) return "number";
  return value.type_name();
}

std::string Join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

Json VectorJson(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

// Reads the keys of the object `json` at `path` that `schema` declares into *options; keys in
// `objects` are nested objects or arrays the caller reads itself. Unknown keys, wrong types and
// values that are not among a field's choices are errors (unless the field does not apply to the
// options read, or `lenient`: the options of an unselected solver are not validated, their keys
// are); ranges are checked afterwards by the options' IsValid (which validates what applies).
// With `reject_inapplicable`, a key whose field does not apply (e.g. a helix key on a straight
// rod) is an error naming when it applies.
template <typename Options>
bool ReadFields(const Json& json, const warmstart::OptionSchema<Options>& schema,
                const std::string& path, const std::vector<std::string>& objects,
                bool reject_inapplicable, Options* options, std::string* error,
                bool lenient = false) {
  using Kind = warmstart::OptionKind;
  if (!json.is_object()) {
    *error = path + ": expected an object, got " + TypeName(json);
    return false;
  }
  std::vector<std::string> allowed = schema.Keys();
  allowed.insert(allowed.end(), objects.begin(), objects.end());
  const std::set<std::string> nested(objects.begin(), objects.end());
  Options read = *options;
  // Choices that are not allowed: an error only if their field applies once all keys are read.
  std::vector<std::pair<const typename warmstart::OptionSchema<Options>::Field*, std::string>>
      bad_choices;
  for (auto it = json.begin(); it != json.end(); ++it) {
    const std::string key = Join(path, it.key());
    if (nested.count(it.key()) != 0) continue;
    const auto* field = schema.Find(it.key());
    if (field == nullptr) {
      *error = "key \"" + key + "\" is unknown (allowed keys: " + warmstart::JoinChoices(allowed) +
               ")";
      return false;
    }
    const Json& value = it.value();
    auto type_error = [&](const std::string& expected) {
      *error = key + ": expected " + expected + ", got " + TypeName(value) + " " + value.dump();
      return false;
    };
    switch (field->kind) {
      case Kind::kNumber:
        if (!value.is_number()) {
          return type_error("a number" + (field->unit.empty() ? "" : " (" + field->unit + ")"));
        }
        field->set_number(&read, value.get<double>());
        break;
      case Kind::kInteger: {
        const bool integral = value.is_number_integer() || value.is_number_unsigned() ||
                              (value.is_number_float() && std::isfinite(value.get<double>()) &&
                               std::floor(value.get<double>()) == value.get<double>());
        if (!integral) return type_error("an integer");
        const double number = value.get<double>();
        if (!field->range.Contains(number)) {
          *error = warmstart::OutOfRangeMessage(key, value.dump(), field->AllowedText());
          return false;
        }
        field->set_number(&read, number);
        break;
      }
      case Kind::kBoolean:
        if (!value.is_boolean()) return type_error("true or false");
        field->set_boolean(&read, value.get<bool>());
        break;
      case Kind::kChoice:
        if (!value.is_string()) return type_error("a string");
        if (!field->set_choice(&read, value.get<std::string>())) {
          bad_choices.emplace_back(field, value.get<std::string>());
        }
        break;
      case Kind::kVector3:
        if (!value.is_array() || value.size() != 3 || !value[0].is_number() ||
            !value[1].is_number() || !value[2].is_number()) {
          return type_error("an array of 3 numbers" +
                            (field->unit.empty() ? "" : " (" + field->unit + ")"));
        }
        field->set_vector(&read, Eigen::Vector3d(value[0].get<double>(), value[1].get<double>(),
                                                 value[2].get<double>()));
        break;
    }
  }
  for (const auto& [field, value] : bad_choices) {
    if (lenient || !field->AppliesTo(read)) continue;
    *error = warmstart::NotAllowedMessage(Join(path, field->key), value, field->choices);
    return false;
  }
  if (reject_inapplicable) {
    for (auto it = json.begin(); it != json.end(); ++it) {
      const auto* field = schema.Find(it.key());
      if (field != nullptr && !field->AppliesTo(read)) {
        *error = "key \"" + Join(path, it.key()) + "\" applies only with " + field->condition_text;
        return false;
      }
    }
  }
  *options = read;
  return true;
}

// The fields of `schema` that apply to `options`, as JSON.
template <typename Options>
void WriteFields(const warmstart::OptionSchema<Options>& schema, const Options& options,
                 Json* json) {
  using Kind = warmstart::OptionKind;
  for (const auto& field : schema.fields()) {
    if (!field.AppliesTo(options)) continue;
    switch (field.kind) {
      case Kind::kNumber: (*json)[field.key] = field.get_number(options); break;
      case Kind::kInteger: (*json)[field.key] = static_cast<long long>(field.get_number(options)); break;
      case Kind::kBoolean: (*json)[field.key] = field.get_boolean(options); break;
      case Kind::kChoice: (*json)[field.key] = field.get_choice(options); break;
      case Kind::kVector3: (*json)[field.key] = VectorJson(field.get_vector(options)); break;
    }
  }
}

// The scene's own keys (the rest are objects and arrays read below).
const warmstart::OptionSchema<Scene>& SceneSchema() {
  using warmstart::NumberRange;
  static const warmstart::OptionSchema<Scene> schema = [] {
    warmstart::OptionSchema<Scene> s;
    s.Include(SimulatorStepSchema(),
              [](Scene& scene) -> SimulatorOptions& { return scene.simulator; });
    s.Integer("steps", 0, 100'000'000, [](Scene& scene) -> int& { return scene.num_steps; });
    s.Boolean("strict", [](Scene& scene) -> bool& { return scene.strict; },
              "a step that ends above solver.constraint_tolerance is an error (exit status 3)");
    return s;
  }();
  return schema;
}

const std::vector<std::string>& SceneObjectKeys() {
  static const std::vector<std::string> keys = {"description", "gravity", "damping",
                                                "external_forces", "solver", "warm_start",
                                                "rods", "ground", "rod_contacts",
                                                "connections", "tree", "net"};
  return keys;
}

bool ParseRod(const Json& json, const std::string& path, RodDescription* rod, std::string* error) {
  if (!json.is_object()) {
    *error = path + ": expected an object, got " + TypeName(json);
    return false;
  }
  // The shape picks the defaults: the paper's bending rod or its helix.
  RodDescription shaped;
  if (json.contains("shape")) {
    if (!ReadFields(Json{{"shape", json.at("shape")}}, RodDescriptionSchema(), path, {}, false,
                    &shaped, error)) {
      return false;
    }
  }
  RodDescription parsed = shaped.shape == RodShape::kStraight ? PaperBendingRod() : PaperHelix();
  if (!ReadFields(json, RodDescriptionSchema(), path, {}, /*reject_inapplicable=*/true, &parsed,
                  error)) {
    return false;
  }
  std::string message;
  if (!parsed.IsValid(&message)) {
    *error = path + "." + message;
    return false;
  }
  *rod = parsed;
  return true;
}

bool ParseSolver(const Json& json, ProjectionSolverOptions* solver, std::string* error) {
  ProjectionSolverOptions parsed = *solver;
  if (!ReadFields(json, ProjectionSolverSchema(), "solver", {"ceres"}, false, &parsed, error)) {
    return false;
  }
  // The Ceres options' keys are always checked, their values only when the Ceres step runs.
  if (json.contains("ceres") &&
      !ReadFields(json.at("ceres"), RodCeresSolverSchema(), "solver.ceres", {}, false,
                  &parsed.ceres, error, parsed.type != ProjectionSolverType::kCeres)) {
    return false;
  }
  if (!parsed.IsValid(error)) return false;
  *solver = parsed;
  return true;
}

bool ParseExternalForces(const Json& json, const std::vector<RodDescription>& rods,
                         std::vector<ExternalForce>* forces, std::string* error) {
  if (!json.is_array()) {
    *error = "external_forces: expected an array, got " + TypeName(json);
    return false;
  }
  for (size_t f = 0; f < json.size(); ++f) {
    const std::string path = "external_forces[" + std::to_string(f) + "]";
    const Json& entry = json[f];
    ExternalForce force;
    if (!ReadFields(entry, ExternalForceSchema(), path, {"rod", "segment"}, false, &force,
                    error)) {
      return false;
    }
    for (const char* key : {"rod", "segment"}) {
      if (!entry.contains(key)) continue;
      if (!entry.at(key).is_number_integer()) {
        *error = path + "." + key + ": expected an integer, got " + entry.at(key).dump();
        return false;
      }
      (std::string(key) == "rod" ? force.rod : force.segment) = entry.at(key).get<int>();
    }
    forces->push_back(force);
  }
  SceneEffects effects;
  effects.external_forces = *forces;
  return effects.IsValid(rods, error);
}

// One side of a connection: {"rod": i, "segment": j or "start" or "end", "at": "start" or
// "end"} ("at" only with an integer segment; default "end").
bool ParseJunctionSide(const Json& json, const std::string& path, JunctionSide* side,
                       std::string* error) {
  if (!json.is_object()) {
    *error = path + ": expected an object, got " + TypeName(json);
    return false;
  }
  static const std::vector<std::string> kKeys = {"rod", "segment", "at"};
  for (auto it = json.begin(); it != json.end(); ++it) {
    if (std::find(kKeys.begin(), kKeys.end(), it.key()) == kKeys.end()) {
      *error = "key \"" + Join(path, it.key()) + "\" is unknown (allowed keys: " +
               warmstart::JoinChoices(kKeys) + ")";
      return false;
    }
  }
  JunctionSide parsed;
  if (!json.contains("rod") || !json.at("rod").is_number_integer()) {
    *error = path + ".rod: expected an integer (a rod index), got " +
             (json.contains("rod") ? json.at("rod").dump() : std::string("nothing"));
    return false;
  }
  parsed.rod = json.at("rod").get<int>();
  if (!json.contains("segment")) {
    *error = path + ".segment: expected an integer or \"start\" or \"end\", got nothing";
    return false;
  }
  const Json& segment = json.at("segment");
  if (segment.is_string()) {
    const std::string name = segment.get<std::string>();
    if (name != "start" && name != "end") {
      *error = warmstart::NotAllowedMessage(path + ".segment", name, {"start", "end", "an integer"});
      return false;
    }
    if (json.contains("at")) {
      *error = "key \"" + path + ".at\" applies only with an integer segment";
      return false;
    }
    parsed.segment = name == "start" ? 0 : -1;
    parsed.end = name == "start" ? SegmentEnd::kStart : SegmentEnd::kEnd;
  } else if (segment.is_number_integer()) {
    parsed.segment = segment.get<int>();
    if (json.contains("at")) {
      const Json& at = json.at("at");
      if (!at.is_string() || (at.get<std::string>() != "start" && at.get<std::string>() != "end")) {
        *error = warmstart::NotAllowedMessage(path + ".at", at.is_string() ? at.get<std::string>()
                                                                           : at.dump(),
                                              {"start", "end"});
        return false;
      }
      parsed.end = at.get<std::string>() == "start" ? SegmentEnd::kStart : SegmentEnd::kEnd;
    }
  } else {
    *error = path + ".segment: expected an integer or \"start\" or \"end\", got " +
             TypeName(segment) + " " + segment.dump();
    return false;
  }
  *side = parsed;
  return true;
}

bool ParseConnections(const Json& json, std::vector<JunctionDescription>* junctions,
                      std::string* error) {
  if (!json.is_array()) {
    *error = "connections: expected an array, got " + TypeName(json);
    return false;
  }
  for (size_t j = 0; j < json.size(); ++j) {
    const std::string path = "connections[" + std::to_string(j) + "]";
    const Json& entry = json[j];
    JunctionDescription junction;
    if (!ReadFields(entry, JunctionSchema(), path, {"a", "b"}, /*reject_inapplicable=*/true,
                    &junction, error)) {
      return false;
    }
    for (const char* key : {"a", "b"}) {
      if (!entry.contains(key)) {
        *error = "key \"" + path + "." + key + "\": both sides of a connection are required";
        return false;
      }
      if (!ParseJunctionSide(entry.at(key), path + "." + key,
                             std::string(key) == "a" ? &junction.a : &junction.b, error)) {
        return false;
      }
    }
    junctions->push_back(junction);
  }
  return true;
}

}  // namespace

bool BuildSceneModel(const Scene& scene, RodModel* model, std::string* error) {
  return RodModel::Build(scene.rods, scene.junctions, scene.effects, model, error);
}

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
  if (!ReadFields(json, SceneSchema(), "", SceneObjectKeys(), false, &parsed, &message)) {
    return fail();
  }
  if (json.contains("description")) {
    if (!json.at("description").is_string()) {
      message = "description: expected a string, got " + TypeName(json.at("description"));
      return fail();
    }
    parsed.description = json.at("description").get<std::string>();
  }
  if (json.contains("gravity") &&
      !ReadFields(Json{{"gravity", json.at("gravity")}}, GravitySchema(), "", {}, false,
                  &parsed.effects, &message)) {
    return fail();
  }
  if (json.contains("damping") &&
      !ReadFields(json.at("damping"), DampingSchema(), "damping", {}, false, &parsed.effects,
                  &message)) {
    return fail();
  }
  if (json.contains("solver") &&
      !ParseSolver(json.at("solver"), &parsed.simulator.solver, &message)) {
    return fail();
  }
  if (json.contains("warm_start") &&
      !ReadFields(json.at("warm_start"), warmstart::ClassicalWarmStartSchema(), "warm_start", {},
                  false, &parsed.simulator.warm_start, &message)) {
    return fail();
  }
  if (json.contains("ground") &&
      !ReadFields(json.at("ground"), GroundSchema(), "ground", {}, false,
                  &parsed.ground.emplace(), &message)) {
    return fail();
  }
  if (json.contains("rod_contacts") &&
      !ReadFields(json.at("rod_contacts"), RodContactSchema(), "rod_contacts", {}, false,
                  &parsed.rod_contacts.emplace(), &message)) {
    return fail();
  }
  if (parsed.ground && !parsed.ground->IsValid(&message)) return fail();
  if (parsed.rod_contacts && !parsed.rod_contacts->IsValid(&message)) return fail();
  const bool generated = json.contains("tree") || json.contains("net");
  if (json.contains("rods") && !json.at("rods").is_array()) {
    message = "rods: expected an array, got " + TypeName(json.at("rods"));
    return fail();
  }
  if (!generated && (!json.contains("rods") || json.at("rods").empty())) {
    message = "key \"rods\": at least one rod is required (or a \"tree\" or \"net\")";
    return fail();
  }
  const Json rods = json.contains("rods") ? json.at("rods") : Json::array();
  for (size_t r = 0; r < rods.size(); ++r) {
    RodDescription rod;
    if (!ParseRod(rods[r], "rods[" + std::to_string(r) + "]", &rod, &message)) return fail();
    parsed.rods.push_back(rod);
  }
  // Connections name the rods of "rods" and of the generators, in that order.
  if (json.contains("connections") &&
      !ParseConnections(json.at("connections"), &parsed.junctions, &message)) {
    return fail();
  }
  if (json.contains("tree")) {
    TreeOptions tree;
    if (!ReadFields(json.at("tree"), TreeSchema(), "tree", {}, false, &tree, &message) ||
        !tree.IsValid(&message)) {
      return fail();
    }
    GenerateTree(tree, &parsed.rods, &parsed.junctions);
  }
  if (json.contains("net")) {
    NetOptions net;
    if (!ReadFields(json.at("net"), NetSchema(), "net", {}, false, &net, &message) ||
        !net.IsValid(&message)) {
      return fail();
    }
    GenerateNet(net, &parsed.rods, &parsed.junctions);
  }
  if (!ValidateJunctions(parsed.rods, parsed.junctions, &message)) return fail();
  if (json.contains("external_forces") &&
      !ParseExternalForces(json.at("external_forces"), parsed.rods,
                           &parsed.effects.external_forces, &message)) {
    return fail();
  }
  if (!parsed.effects.IsValid(parsed.rods, &message)) return fail();
  if (!CheckSimulatorOptions(parsed.simulator, &message)) return fail();
  *scene = std::move(parsed);
  return true;
}

// Builds the DOM like nlohmann's own parser but records the parse error's message instead of
// throwing (library code reports errors as a status; only the apps' main catches).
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
  WriteFields(SceneSchema(), scene, &json);
  WriteFields(GravitySchema(), scene.effects, &json);
  Json damping = Json::object();
  WriteFields(DampingSchema(), scene.effects, &damping);
  json["damping"] = damping;
  Json solver = Json::object();
  WriteFields(ProjectionSolverSchema(), scene.simulator.solver, &solver);
  Json ceres = Json::object();
  WriteFields(RodCeresSolverSchema(), scene.simulator.solver.ceres, &ceres);
  solver["ceres"] = ceres;
  json["solver"] = solver;
  Json warm_start = Json::object();
  WriteFields(warmstart::ClassicalWarmStartSchema(), scene.simulator.warm_start, &warm_start);
  json["warm_start"] = warm_start;
  json["rods"] = Json::array();
  for (const RodDescription& rod : scene.rods) {
    Json entry = Json::object();
    WriteFields(RodDescriptionSchema(), rod, &entry);
    json["rods"].push_back(entry);
  }
  if (!scene.junctions.empty()) {
    json["connections"] = Json::array();
    for (const JunctionDescription& junction : scene.junctions) {
      Json entry = Json::object();
      WriteFields(JunctionSchema(), junction, &entry);
      for (const auto& [key, side] : {std::pair<const char*, const JunctionSide&>("a", junction.a),
                                      std::pair<const char*, const JunctionSide&>("b", junction.b)}) {
        entry[key] = {{"rod", side.rod}, {"segment", side.segment},
                      {"at", SegmentEndToString(side.end)}};
      }
      json["connections"].push_back(entry);
    }
  }
  if (scene.ground) {
    Json ground = Json::object();
    WriteFields(GroundSchema(), *scene.ground, &ground);
    json["ground"] = ground;
  }
  if (scene.rod_contacts) {
    Json contacts = Json::object();
    WriteFields(RodContactSchema(), *scene.rod_contacts, &contacts);
    json["rod_contacts"] = contacts;
  }
  if (!scene.effects.external_forces.empty()) {
    json["external_forces"] = Json::array();
    for (const ExternalForce& force : scene.effects.external_forces) {
      Json entry = {{"rod", force.rod}, {"segment", force.segment}};
      WriteFields(ExternalForceSchema(), force, &entry);
      json["external_forces"].push_back(entry);
    }
  }
  return json;
}

bool SetSceneOption(const std::string& key_path, const std::string& text, const std::string& name,
                    Scene* scene, std::string* error) {
  const size_t dot = key_path.find('.');
  const std::string object = dot == std::string::npos ? "" : key_path.substr(0, dot);
  const std::string key = dot == std::string::npos ? key_path : key_path.substr(dot + 1);
  if (object.empty()) return SceneSchema().SetFromText(key, text, name, scene, error);
  if (object == "solver") {
    return ProjectionSolverSchema().SetFromText(key, text, name, &scene->simulator.solver, error);
  }
  if (object == "warm_start") {
    return warmstart::ClassicalWarmStartSchema().SetFromText(key, text, name,
                                                             &scene->simulator.warm_start, error);
  }
  if (error != nullptr) *error = name + ": no scene option \"" + key_path + "\"";
  return false;
}

std::string SceneOptionAllowed(const std::string& key_path) {
  const size_t dot = key_path.find('.');
  const std::string object = dot == std::string::npos ? "" : key_path.substr(0, dot);
  const std::string key = dot == std::string::npos ? key_path : key_path.substr(dot + 1);
  if (object.empty()) {
    const auto* field = SceneSchema().Find(key);
    return field != nullptr ? field->AllowedText() : "";
  }
  if (object == "solver") {
    const auto* field = ProjectionSolverSchema().Find(key);
    return field != nullptr ? field->AllowedText() : "";
  }
  if (object == "warm_start") {
    const auto* field = warmstart::ClassicalWarmStartSchema().Find(key);
    return field != nullptr ? field->AllowedText() : "";
  }
  return "";
}

}  // namespace rod
