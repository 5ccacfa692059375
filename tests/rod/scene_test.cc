// Checks scene parsing: defaults, every shipped scene loads, and bad input gives an error that
// names the file, the key and the allowed range without touching the output.
#include "rod/scene.h"

#include "rod/assembly_generators.h"
#include "rod/rod_kernels.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

namespace rod {
namespace {

std::string SourceDir() {
  const char* dir = std::getenv("WARMSTART_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

std::string ParseError(const std::string& text) {
  Scene scene;
  scene.num_steps = 12345;  // must stay untouched
  std::string error;
  EXPECT_FALSE(ParseScene(nlohmann::json::parse(text), "test.json", &scene, &error)) << text;
  EXPECT_EQ(scene.num_steps, 12345);
  return error;
}

void ExpectErrorMentions(const std::string& text, const std::vector<std::string>& parts) {
  const std::string error = ParseError(text);
  for (const std::string& part : parts) {
    EXPECT_NE(error.find(part), std::string::npos) << "'" << part << "' not in: " << error;
  }
}

TEST(SceneTest, MinimalSceneGetsThePaperDefaults) {
  Scene scene;
  std::string error;
  ASSERT_TRUE(ParseScene(nlohmann::json::parse(R"({"rods": [{}]})"), "s", &scene, &error)) << error;
  ASSERT_EQ(scene.rods.size(), 1u);
  EXPECT_EQ(scene.rods[0].num_segments, 30);
  EXPECT_EQ(scene.rods[0].length, 4.0);
  EXPECT_EQ(scene.rods[0].young_modulus, 1e5);
  EXPECT_EQ(scene.rods[0].fixed, FixedEnds::kFirst);
  EXPECT_EQ(scene.simulator.time_step_in_seconds, 0.02);
  EXPECT_EQ(scene.simulator.solver.inner.policy, warmstart::StoppingPolicy::kPerStep);
  EXPECT_EQ(scene.effects.gravity, Vector3::Zero());  // effects are off unless asked for
}

TEST(SceneTest, HelixGetsThePaperHelixDefaults) {
  Scene scene;
  std::string error;
  ASSERT_TRUE(ParseScene(nlohmann::json::parse(R"({"rods": [{"shape": "helix"}]})"), "s", &scene,
                         &error))
      << error;
  EXPECT_EQ(scene.rods[0].num_segments, 60);
  EXPECT_EQ(scene.rods[0].windings, 2.5);
  EXPECT_EQ(scene.rods[0].torsion_modulus, 1e5);
}

TEST(SceneTest, EveryShippedSceneLoadsAndBuildsAModel) {
  const std::filesystem::path dir = std::filesystem::path(SourceDir()) / "scenes";
  ASSERT_TRUE(std::filesystem::exists(dir)) << dir;
  int num_scenes = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".json") continue;
    Scene scene;
    std::string error;
    ASSERT_TRUE(LoadSceneFile(entry.path().string(), &scene, &error)) << error;
    RodModel model;
    EXPECT_TRUE(BuildSceneModel(scene, &model, &error)) << error;
    ++num_scenes;
  }
  EXPECT_GE(num_scenes, 5);
}

TEST(SceneTest, RoundTripThroughJsonKeepsTheScene) {
  Scene scene;
  std::string error;
  ASSERT_TRUE(LoadSceneFile(SourceDir() + "/scenes/two_rods.json", &scene, &error)) << error;
  Scene again;
  ASSERT_TRUE(ParseScene(SceneToJson(scene), "round trip", &again, &error)) << error;
  EXPECT_EQ(SceneToJson(again), SceneToJson(scene));
}

TEST(SceneTest, ContactKeysAreParsedValidatedAndRoundTripped) {
  Scene scene;
  std::string error;
  ASSERT_TRUE(ParseScene(nlohmann::json::parse(
                             R"({"rods": [{}], "ground": {"height": -1, "friction": 0.4}})"),
                         "s", &scene, &error))
      << error;
  ASSERT_TRUE(scene.ground.has_value());
  EXPECT_EQ(scene.ground->height, -1);
  EXPECT_EQ(scene.ground->friction, 0.4);
  EXPECT_FALSE(scene.rod_contacts.has_value());
  EXPECT_TRUE(scene.HasContacts());
  Scene again;
  ASSERT_TRUE(ParseScene(SceneToJson(scene), "round trip", &again, &error)) << error;
  EXPECT_EQ(SceneToJson(again), SceneToJson(scene));
  ExpectErrorMentions(R"({"rods": [{}], "ground": {"friction": -1}})",
                      {"test.json", "ground.friction", ">= 0"});
  ExpectErrorMentions(R"({"rods": [{}], "ground": {"restitution": 2}})",
                      {"ground.restitution", "[0, 1]"});
  ExpectErrorMentions(R"({"rods": [{}], "ground": {"normal": [0, 0, 0]}})", {"normal"});
  ExpectErrorMentions(R"({"rods": [{}], "rod_contacts": {"sweeps": 0}})",
                      {"rod_contacts.sweeps"});
  ExpectErrorMentions(R"({"rods": [{}], "rod_contacts": {"frixion": 0.1}})",
                      {"rod_contacts.frixion", "friction"});
}

TEST(SceneTest, UnknownKeyIsAnErrorNamingTheKey) {
  ExpectErrorMentions(R"({"rods": [{}], "time_stpe": 0.1})", {"test.json", "time_stpe", "time_step"});
  ExpectErrorMentions(R"({"rods": [{"radius": 0.1, "colour": "red"}]})", {"rods[0].colour"});
  ExpectErrorMentions(R"({"rods": [{}], "solver": {"tolerance": 1e-3}})", {"solver.tolerance"});
}

TEST(SceneTest, OutOfRangeValuesNameKeyValueAndRange) {
  ExpectErrorMentions(R"({"rods": [{"radius": -0.05}]})", {"rods[0].radius", "-0.05", "> 0"});
  ExpectErrorMentions(R"({"rods": [{"segments": 0}]})", {"rods[0].segments", "[1,"});
  ExpectErrorMentions(R"({"rods": [{}], "time_step": 0})", {"time_step", "> 0"});
  ExpectErrorMentions(R"({"rods": [{}], "time_step": -1})", {"time_step"});
  ExpectErrorMentions(R"({"rods": [{}], "solver": {"relative_tolerance": 2}})",
                      {"solver.relative_tolerance", "[0, 1)"});
}

TEST(SceneTest, WrongTypesAndChoicesAreErrors) {
  ExpectErrorMentions(R"({"rods": [{}], "steps": "ten"})", {"steps", "integer"});
  ExpectErrorMentions(R"({"rods": [{}], "steps": 2.5})", {"steps", "integer"});
  ExpectErrorMentions(R"({"rods": [{}], "gravity": [0, -9.81]})", {"gravity", "3 numbers"});
  ExpectErrorMentions(R"({"rods": [{}], "solver": {"type": "multigrid"}})",
                      {"solver.type", "multigrid", "direct"});
  ExpectErrorMentions(R"({"rods": [{"fixed": "middle"}]})", {"rods[0].fixed", "both"});
  ExpectErrorMentions(R"({"rods": [{"shape": "helix", "length": 3}]})", {"rods[0].length"});
  ExpectErrorMentions(R"({"rods": []})", {"rods"});
  ExpectErrorMentions(R"([1, 2])", {"object"});
}

TEST(SceneTest, CeresOptionsAreParsedValidatedAndRoundTripped) {
  Scene scene;
  std::string error;
  ASSERT_TRUE(ParseScene(nlohmann::json::parse(R"({"rods": [{}], "solver": {"type": "ceres",
      "ceres": {"trust_region": "dogleg", "linear_solver": "dense_qr", "max_iterations": 7,
                "function_tolerance": 1e-6}}})"),
                         "s", &scene, &error))
      << error;
  Scene unused;
  EXPECT_TRUE(ParseScene(nlohmann::json::parse(R"({"rods": [{}], "solver": {"type": "cg",
      "ceres": {"trust_region": "not_used_by_cg"}}})"), "cg", &unused, &error))
      << "an unselected solver's options are not validated: " << error;
  EXPECT_EQ(scene.simulator.solver.ceres.trust_region, "dogleg");
  EXPECT_EQ(scene.simulator.solver.ceres.linear_solver, "dense_qr");
  EXPECT_EQ(scene.simulator.solver.ceres.max_iterations, 7);
  EXPECT_EQ(scene.simulator.solver.ceres.function_tolerance, 1e-6);
  Scene again;
  ASSERT_TRUE(ParseScene(SceneToJson(scene), "again", &again, &error)) << error;
  EXPECT_EQ(again.simulator.solver.ceres.trust_region, "dogleg");
  EXPECT_EQ(again.simulator.solver.ceres.max_iterations, 7);
  // The Ceres options are validated when the Ceres step is selected (their keys always).
  ExpectErrorMentions(
      R"({"rods": [{}], "solver": {"type": "ceres", "ceres": {"trust_region": "line_search"}}})",
                      {"solver.ceres.trust_region", "line_search", "levenberg_marquardt, dogleg"});
  ExpectErrorMentions(
      R"({"rods": [{}], "solver": {"type": "ceres", "ceres": {"linear_solver": "lu"}}})",
                      {"solver.ceres.linear_solver", "lu", "sparse_normal_cholesky"});
  ExpectErrorMentions(R"({"rods": [{}], "solver": {"ceres": {"max_iterations": 0}}})",
                      {"solver.ceres.max_iterations"});
  ExpectErrorMentions(R"({"rods": [{}], "solver": {"ceres": {"thread_count": 2}}})",
                      {"solver.ceres.thread_count"});
}

TEST(SceneTest, DeflatedConjugateGradientOptionsAreParsedValidatedAndRoundTripped) {
  Scene scene;
  std::string error;
  ASSERT_TRUE(ParseScene(nlohmann::json::parse(R"({"rods": [{}], "solver": {"type": "deflated_cg",
      "preconditioner": "block_jacobi", "recycled_dimension": 12, "harvest_num_directions": 40,
      "max_condition_number": 1e6, "max_rate_ratio": 1.5}})"),
                         "s", &scene, &error))
      << error;
  const ProjectionSolverOptions& solver = scene.simulator.solver;
  EXPECT_EQ(solver.type, ProjectionSolverType::kDeflatedConjugateGradient);
  EXPECT_EQ(solver.preconditioner, warmstart::PreconditionerType::kBlockJacobi);
  EXPECT_EQ(solver.deflated.recycled_dimension, 12);
  EXPECT_EQ(solver.deflated.harvest_num_directions, 40);
  EXPECT_EQ(solver.deflated.max_condition_number, 1e6);
  EXPECT_EQ(solver.deflated.max_rate_ratio, 1.5);
  Scene again;
  ASSERT_TRUE(ParseScene(SceneToJson(scene), "again", &again, &error)) << error;
  EXPECT_EQ(again.simulator.solver.type, ProjectionSolverType::kDeflatedConjugateGradient);
  EXPECT_EQ(again.simulator.solver.deflated.recycled_dimension, 12);
  EXPECT_EQ(again.simulator.solver.deflated.max_rate_ratio, 1.5);
  // The space's keys are written only for deflated_cg, as the Ceres keys only for ceres.
  EXPECT_FALSE(SceneToJson(Scene{}).at("solver").contains("recycled_dimension"));
  // Each bad value names the key, the value and the range (the library's schema declares them).
  for (const auto& [text, key, value, range] :
       std::vector<std::tuple<std::string, std::string, std::string, std::string>>{
           {R"("recycled_dimension": 0)", "solver.recycled_dimension", "0", "[1, 256], an integer"},
           {R"("recycled_dimension": 300)", "solver.recycled_dimension", "300",
            "[1, 256], an integer"},
           {R"("harvest_num_directions": 0)", "solver.harvest_num_directions", "0",
            "[1, 512], an integer"},
           {R"("max_condition_number": 1)", "solver.max_condition_number", "1", "> 1"},
           {R"("max_rate_ratio": 0)", "solver.max_rate_ratio", "0", "> 0"}}) {
    const std::string message =
        ParseError(R"({"rods": [{}], "solver": {"type": "deflated_cg", )" + text + "}}");
    EXPECT_NE(message.find(key + ": value " + value + " is out of range (" + range + ")"),
              std::string::npos)
        << message;
  }
  // With another type the space's values are not used, so they are not validated (integers
  // excepted: the reader checks every integer's range before converting it).
  Scene cg;
  EXPECT_TRUE(ParseScene(nlohmann::json::parse(
                             R"({"rods": [{}], "solver": {"type": "cg", "max_rate_ratio": 0}})"),
                         "cg", &cg, &error))
      << error;
  // The command line goes through the same declaration.
  EXPECT_TRUE(SetSceneOption("solver.type", "deflated_cg", "--solver", &scene, &error)) << error;
  EXPECT_TRUE(SetSceneOption("solver.recycled_dimension", "16", "--recycled-dimension", &scene,
                             &error))
      << error;
  EXPECT_EQ(scene.simulator.solver.deflated.recycled_dimension, 16);
  EXPECT_FALSE(SetSceneOption("solver.recycled_dimension", "0", "--recycled-dimension", &scene,
                              &error));
  EXPECT_EQ(error, "--recycled-dimension: value '0' is out of range ([1, 256], an integer)");
  EXPECT_EQ(scene.simulator.solver.deflated.recycled_dimension, 16);  // unchanged
}

TEST(SceneTest, MissingAndMalformedFilesAreErrorsNamingTheFile) {
  Scene scene;
  std::string error;
  EXPECT_FALSE(LoadSceneFile("/nonexistent/scene.json", &scene, &error));
  EXPECT_NE(error.find("/nonexistent/scene.json"), std::string::npos) << error;
  const std::string path = testing::TempDir() + "/malformed_scene.json";
  { std::ofstream(path) << "{\"rods\": [ {}, }"; }
  EXPECT_FALSE(LoadSceneFile(path, &scene, &error));
  EXPECT_NE(error.find("malformed"), std::string::npos) << error;
  EXPECT_NE(error.find(path), std::string::npos) << error;
}

TEST(SceneTest, SampledScenariosStayInTable1Ranges) {
  std::mt19937 random(42);
  for (int i = 0; i < 100; ++i) {
    const RodDescription rod = SampleBendingRod({}, random);
    EXPECT_GE(rod.num_segments, 10);
    EXPECT_LE(rod.num_segments, 55);
    EXPECT_GE(rod.young_modulus, 1e4);
    EXPECT_LE(rod.young_modulus, 1e6);
    EXPECT_LE(rod.angle_deg, 45);
    const RodDescription helix = SampleHelix({}, random);
    EXPECT_GE(helix.num_segments, 45);
    EXPECT_LE(helix.windings, 3.0);
    std::string error;
    EXPECT_TRUE(rod.IsValid(&error)) << error;
    EXPECT_TRUE(helix.IsValid(&error)) << error;
  }
}

// The keys listed in docs/scenes.md under "## <heading>" (the first column, `key`, of its table).
std::set<std::string> DocumentedKeys(const std::string& heading) {
  std::ifstream file(SourceDir() + "/docs/scenes.md");
  std::set<std::string> keys;
  std::string line;
  bool inside = false;
  while (std::getline(file, line)) {
    if (line.rfind("## ", 0) == 0) {
      inside = line == "## " + heading;
      continue;
    }
    if (!inside || line.rfind("| `", 0) != 0) continue;
    const size_t end = line.find('`', 3);
    if (end != std::string::npos) keys.insert(line.substr(3, end - 3));
  }
  return keys;
}

template <typename Options>
std::set<std::string> DeclaredKeys(const warmstart::OptionSchema<Options>& schema,
                                   std::initializer_list<std::string> extra = {}) {
  std::set<std::string> keys(extra);
  for (const std::string& key : schema.Keys()) keys.insert(key);
  return keys;
}

// The scene reference documents exactly the keys the schemas declare: a key added, renamed or
// removed in code and not in docs/scenes.md (or the other way round) fails here.
TEST(SceneTest, DocsListEveryDeclaredKeyAndNoOther) {
  EXPECT_EQ(DocumentedKeys("`solver`"), DeclaredKeys(ProjectionSolverSchema(), {"ceres"}));
  EXPECT_EQ(DocumentedKeys("`solver.ceres`"), DeclaredKeys(RodCeresSolverSchema()));
  EXPECT_EQ(DocumentedKeys("`warm_start`"), DeclaredKeys(warmstart::ClassicalWarmStartSchema()));
  EXPECT_EQ(DocumentedKeys("`damping`"), DeclaredKeys(DampingSchema()));
  EXPECT_EQ(DocumentedKeys("`external_forces` (each entry)"),
            DeclaredKeys(ExternalForceSchema(), {"rod", "segment"}));
  EXPECT_EQ(DocumentedKeys("`rods` (each entry)"), DeclaredKeys(RodDescriptionSchema()));
  EXPECT_EQ(DocumentedKeys("`ground`"), DeclaredKeys(GroundSchema()));
  EXPECT_EQ(DocumentedKeys("`rod_contacts`"), DeclaredKeys(RodContactSchema()));
  EXPECT_EQ(DocumentedKeys("`connections` (each entry)"), DeclaredKeys(JunctionSchema()));
  EXPECT_EQ(DocumentedKeys("`tree`"), DeclaredKeys(TreeSchema()));
  EXPECT_EQ(DocumentedKeys("`net`"), DeclaredKeys(NetSchema()));
  EXPECT_EQ(DocumentedKeys("Top level"),
            std::set<std::string>({"description", "time_step", "steps", "substeps",
                                   "max_substeps", "strict", "gravity", "damping", "external_forces", "solver",
                                   "warm_start", "rods", "ground", "rod_contacts",
                                   "connections", "tree", "net"}));
}

// Parses `text` as a scene; false with the message.
bool Parses(const std::string& text, Scene* scene, std::string* error) {
  return ParseScene(nlohmann::json::parse(text), "<test>", scene, error);
}

TEST(SceneTest, ConnectionsJoinTheNamedSegments) {
  Scene scene;
  std::string error;
  ASSERT_TRUE(Parses(R"({"rods": [{"segments": 4, "length": 1}, {"segments": 3, "length": 1,
      "origin": [1, 0, 0], "fixed": "none"}],
      "connections": [{"a": {"rod": 0, "segment": "end"}, "b": {"rod": 1, "segment": 0,
                       "at": "start"}, "type": "elastic", "young_modulus": 2e5}]})",
                     &scene, &error)) << error;
  ASSERT_EQ(scene.junctions.size(), 1u);
  EXPECT_EQ(scene.junctions[0].a.segment, -1);
  EXPECT_EQ(scene.junctions[0].a.end, SegmentEnd::kEnd);
  EXPECT_EQ(scene.junctions[0].b.end, SegmentEnd::kStart);
  EXPECT_EQ(scene.junctions[0].type, JunctionType::kElastic);
  RodModel model;
  ASSERT_TRUE(BuildSceneModel(scene, &model, &error)) << error;
  ASSERT_EQ(model.num_junction_joints(), 1);
  const Joint& junction = model.joints().back();
  EXPECT_EQ(junction.a, 3);
  EXPECT_EQ(junction.b, 4);
  EXPECT_EQ(junction.young_modulus, 2e5);
  // Round trip: the connection is written with integer segments and read back the same.
  Scene again;
  ASSERT_TRUE(ParseScene(SceneToJson(scene), "<again>", &again, &error)) << error;
  ASSERT_EQ(again.junctions.size(), 1u);
  EXPECT_EQ(again.junctions[0].a.segment, -1);
  EXPECT_EQ(again.junctions[0].b.end, SegmentEnd::kStart);
  EXPECT_EQ(again.junctions[0].young_modulus, 2e5);
}

TEST(SceneTest, TreeAndNetGeneratorsMakeTheirStructures) {
  Scene scene;
  std::string error;
  ASSERT_TRUE(Parses(R"({"tree": {"depth": 2, "branching": 3, "segments": 5,
                                  "radius_ratio": 0.5}})", &scene, &error)) << error;
  ASSERT_EQ(scene.rods.size(), 13u);       // 1 + 3 + 9
  EXPECT_EQ(scene.junctions.size(), 12u);  // one per child
  EXPECT_EQ(scene.rods[0].fixed, FixedEnds::kFirst);
  EXPECT_EQ(scene.rods[12].fixed, FixedEnds::kNone);
  EXPECT_DOUBLE_EQ(scene.rods[12].radius, 0.05 * 0.25);  // tapers per level
  Scene net;
  ASSERT_TRUE(Parses(R"({"net": {"rows": 3, "columns": 4, "segments_per_cell": 2}})", &net,
                     &error)) << error;
  ASSERT_EQ(net.rods.size(), 7u);
  EXPECT_EQ(net.junctions.size(), 12u);
  EXPECT_EQ(net.rods[0].num_segments, 6);  // 3 cells of 2
  EXPECT_EQ(net.rods[3].num_segments, 4);  // a column: 2 cells of 2
  // Every junction sits where both rods pass at rest: C = 0 there.
  RodModel model;
  ASSERT_TRUE(BuildSceneModel(net, &model, &error)) << error;
  const RestPose& pose = model.rest_pose();
  for (const Joint& joint : model.joints()) {
    Vector6 value;
    EvaluateJoint(joint, pose.positions[joint.a], pose.orientations[joint.a],
                  pose.positions[joint.b], pose.orientations[joint.b], &value, nullptr, nullptr);
    EXPECT_LT(value.lpNorm<Eigen::Infinity>(), 1e-12);
    if (joint.junction >= 0) {
      EXPECT_LT(joint.joint_point_a.norm(), 0.5 * 0.1 / 2 + 1e-12);
    }
  }
}

TEST(SceneTest, BadAssemblyKeysAreRefusedWithTheKeyNamed) {
  const std::string rods = R"("rods": [{"segments": 4}, {"segments": 4, "fixed": "none"}])";
  struct Case {
    std::string body;
    std::vector<std::string> expected;  // substrings of the message
  };
  const std::vector<Case> cases = {
      {R"("connections": [{"a": {"rod": 2, "segment": 0}, "b": {"rod": 1, "segment": 0}}])",
       {"connections[0].a.rod", "2", "[0, 2)"}},
      {R"("connections": [{"a": {"rod": 0, "segment": 4}, "b": {"rod": 1, "segment": 0}}])",
       {"connections[0].a.segment", "[-4, 4)"}},
      {R"("connections": [{"a": {"rod": 0, "segment": "middle"}, "b": {"rod": 1, "segment": 0}}])",
       {"connections[0].a.segment", "middle", "start, end"}},
      {R"("connections": [{"a": {"rod": 0, "segment": "end", "at": "start"},
                           "b": {"rod": 1, "segment": 0}}])",
       {"connections[0].a.at", "integer segment"}},
      {R"("connections": [{"a": {"rod": 0, "segment": 1}, "b": {"rod": 1, "segment": 0, "at": "top"}}])",
       {"connections[0].b.at", "top"}},
      {R"("connections": [{"a": {"rod": 0, "segment": 1}}])", {"connections[0].b"}},
      {R"("connections": [{"a": {"rod": 0, "segment": 1}, "b": {"rod": 0, "segment": -3}}])",
       {"connections[0].b.segment", "-3"}},
      {R"("connections": [{"a": {"rod": 0, "segment": 1}, "b": {"rod": 1, "segment": 0},
                           "type": "glued"}])",
       {"connections[0].type", "glued", "rigid, elastic"}},
      {R"("connections": [{"a": {"rod": 0, "segment": 1}, "b": {"rod": 1, "segment": 0},
                           "young_modulus": 1e6}])",
       {"connections[0].young_modulus", "type elastic"}},
      {R"("connections": [{"a": {"rod": 0, "segment": 1}, "b": {"rod": 1, "segment": 0},
                           "type": "elastic", "young_modulus": -5}])",
       {"connections[0].young_modulus", "-5", "> 0"}},
      {R"("connections": [{"a": {"rod": 0, "segment": 1.5}, "b": {"rod": 1, "segment": 0}}])",
       {"connections[0].a.segment", "1.5"}},
      {R"("tree": {"depth": 13})", {"tree.depth", "13", "[0, 12]"}},
      {R"("tree": {"branching": 2.5})", {"tree.branching", "integer"}},
      {R"("tree": {"length_ratio": 0})", {"tree.length_ratio", "(0, 1]"}},
      {R"("tree": {"direction": [0, 0, 0]})", {"tree.direction", "non-zero"}},
      {R"("tree": {"leaves": 3})", {"tree.leaves", "unknown"}},
      {R"("net": {"rows": 1})", {"net.rows", "1", "[2, 1000]"}},
      {R"("net": {"pinned": "top"})", {"net.pinned", "top", "corners, edges, none"}},
      {R"("net": {"spacing": -0.1})", {"net.spacing", "> 0"}},
  };
  for (const Case& c : cases) {
    Scene scene;
    scene.num_steps = 12345;
    std::string error;
    EXPECT_FALSE(Parses("{" + rods + ", " + c.body + "}", &scene, &error)) << c.body;
    for (const std::string& expected : c.expected) {
      EXPECT_NE(error.find(expected), std::string::npos) << c.body << "\n" << error;
    }
    EXPECT_EQ(scene.num_steps, 12345) << "the scene must stay untouched";
  }
}

TEST(SceneTest, CommandLineOptionsUseTheSchemasChecks) {
  Scene scene;
  std::string error;
  ASSERT_TRUE(LoadSceneFile(SourceDir() + "/scenes/bending_rod.json", &scene, &error)) << error;
  EXPECT_TRUE(SetSceneOption("solver.relative_tolerance", "1e-3", "--tolerance", &scene, &error));
  EXPECT_EQ(scene.simulator.solver.inner.relative_tolerance, 1e-3);
  EXPECT_FALSE(SetSceneOption("solver.relative_tolerance", "2", "--tolerance", &scene, &error));
  EXPECT_EQ(error, "--tolerance: value '2' is out of range ([0, 1))");
  EXPECT_EQ(scene.simulator.solver.inner.relative_tolerance, 1e-3);  // unchanged
  EXPECT_FALSE(SetSceneOption("solver.type", "magic", "--solver", &scene, &error));
  EXPECT_NE(error.find("allowed: cg, deflated_cg, gauss_seidel"), std::string::npos) << error;
  EXPECT_FALSE(SetSceneOption("solver.type", "guess_only", "--solver", &scene, &error))
      << "the end-to-end mode is not a way to simulate";
  EXPECT_FALSE(SetSceneOption("steps", "2.5", "--steps", &scene, &error));
  EXPECT_TRUE(SetSceneOption("warm_start.type", "projection", "--guess", &scene, &error));
  EXPECT_EQ(scene.simulator.warm_start.type, warmstart::WarmStartType::kProjection);
  EXPECT_EQ(SceneOptionAllowed("solver.stopping"), "per_step, per_system, eisenstat_walker");
  EXPECT_EQ(SceneOptionAllowed("no.such.key"), "");
}

}  // namespace
}  // namespace rod
