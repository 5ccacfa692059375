// Scene files: JSON -> rod descriptions, scene effects and simulator options (docs/scenes.md), and
// the paper's two scenarios (bending rod, helix) with the sampling ranges of its Table 1.
//
// Design note. Parsing is strict: every key must be known (an unknown key is an error that names
// it and lists the allowed ones), every value has a type and a range, and an error message names
// the file, the key path (e.g. rods[1].radius), the value and the allowed range. Defaults are
// those of the paper's Figure 8: a straight rod defaults to the bending rod (phi0 = 0, N = 30,
// L = 4 m, E = 1e5 Pa), a helix to the elastic helix (HR = HH = 0.5 m, 2.5 windings, N = 60,
// G = 1e5 Pa); both are fixed at the first segment. Gravity, damping and forces default to off.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rod/paper_scenarios.h"
#include "rod/rod_contacts.h"
#include "rod/rod_model.h"
#include "rod/step_options.h"

namespace rod {

struct Scene {
  std::string source;       ///< File name (or "<string>"), used in messages.
  std::string description;  ///< Free text from the file.
  int num_steps = 100;      ///< "steps", >= 0.
  /// "strict": unconverged steps (above solver.constraint_tolerance) make the run fail (rodsim
  /// exits with status 3, its outputs written and marked unconverged).
  bool strict = false;
  SimulatorOptions simulator;
  SceneEffects effects;
  /// The rods of "rods", then those of the "tree" and "net" generators.
  std::vector<RodDescription> rods;
  /// The junctions of "connections" (rod indices into `rods`), then the generators' ones.
  std::vector<JunctionDescription> junctions;
  /// "ground": contacts with a half-space (absent: no ground, no collision work).
  std::optional<GroundOptions> ground;
  /// "rod_contacts": contacts between segments (absent: none).
  std::optional<RodContactOptions> rod_contacts;
  bool HasContacts() const { return ground.has_value() || rod_contacts.has_value(); }
};

/// RodModel::Build over the scene's rods, junctions and effects.
bool BuildSceneModel(const Scene& scene, RodModel* model, std::string* error);

/// Parses a scene from JSON. On failure returns false with "<source>: <message>" in `error` and
/// leaves `scene` untouched.
bool ParseScene(const nlohmann::json& json, const std::string& source, Scene* scene,
                std::string* error);

/// Reads and parses a scene file (missing file and malformed JSON are errors naming the file).
bool LoadSceneFile(const std::string& path, Scene* scene, std::string* error);

/// The scene as JSON with every key that applies spelled out (defaults included); ParseScene
/// reads it back.
nlohmann::json SceneToJson(const Scene& scene);

/// Sets the option at `key_path` (a scene key: "steps", "solver.relative_tolerance",
/// "warm_start.type", ...) from text, checked against the schema that declares it (type,
/// range, choices); `name` is what messages call it (e.g. the flag "--tolerance"). False with
/// *error and *scene unchanged. Options that depend on others are checked together afterwards
/// (CheckSimulatorOptions).
bool SetSceneOption(const std::string& key_path, const std::string& text, const std::string& name,
                    Scene* scene, std::string* error);
/// What the option at `key_path` accepts, as the messages say it ("cg, gauss_seidel, ...",
/// "[0, 1)"), for usage texts; empty for an unknown key.
std::string SceneOptionAllowed(const std::string& key_path);

}  // namespace rod
