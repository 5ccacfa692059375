// Checks the model builders (chain and cloth shapes, spring counts, pins, rest lengths) and that
// bad descriptions are rejected with the field, value and range named and the model untouched.
#include "springs/spring_model.h"

#include <limits>

#include <gtest/gtest.h>

namespace springs {
namespace {

SpringModel BuildOrDie(const SpringModelDescription& description) {
  SpringModel model;
  std::string error;
  EXPECT_TRUE(SpringModel::Build(description, &model, &error)) << error;
  return model;
}

TEST(SpringModelTest, ChainHasOneSpringPerLinkAndItsFirstParticlePinned) {
  ChainOptions options;
  options.num_particles = 5;
  options.length = 2.0;
  SpringModelDescription description;
  std::string error;
  ASSERT_TRUE(MakeChainDescription(options, &description, &error)) << error;
  const SpringModel model = BuildOrDie(description);
  EXPECT_EQ(model.num_particles(), 5);
  EXPECT_EQ(model.num_springs(), 4);
  EXPECT_EQ(model.num_free_particles(), 4);
  EXPECT_EQ(model.free_index(0), -1);
  EXPECT_EQ(model.free_index(3), 2);
  EXPECT_EQ(model.free_particles(), (std::vector<int>{1, 2, 3, 4}));
  for (const Spring& spring : model.springs()) EXPECT_DOUBLE_EQ(spring.rest_length, 0.5);
  EXPECT_DOUBLE_EQ(model.particles()[4].position.y(), -2.0);
}

TEST(SpringModelTest, ClothHasStructuralShearAndBendingSpringsAtRest) {
  ClothOptions options;
  options.num_rows = 4;
  options.num_columns = 5;
  options.bending_stiffness = 1;
  SpringModelDescription description;
  std::string error;
  ASSERT_TRUE(MakeClothDescription(options, &description, &error)) << error;
  const SpringModel model = BuildOrDie(description);
  const int structural = 4 * 4 + 3 * 5;  // along rows + along columns
  const int shear = 2 * 3 * 4;           // two diagonals per cell
  const int bending = 4 * 3 + 2 * 5;     // every second particle along rows and columns
  EXPECT_EQ(model.num_springs(), structural + shear + bending);
  EXPECT_EQ(model.num_free_particles(), 20 - 2);
  EXPECT_TRUE(model.particles()[ClothParticle(options, 0, 0)].pinned);
  EXPECT_TRUE(model.particles()[ClothParticle(options, 0, 4)].pinned);
  EXPECT_FALSE(model.particles()[ClothParticle(options, 3, 4)].pinned);
  // Rest lengths from the initial positions: the cloth starts unstressed.
  for (const Spring& spring : model.springs()) {
    const double length =
        (model.particles()[spring.b].position - model.particles()[spring.a].position).norm();
    EXPECT_DOUBLE_EQ(spring.rest_length, length);
  }
}

TEST(SpringModelTest, ClothWithoutShearOrBendingHasOnlyStructuralSprings) {
  ClothOptions options;
  options.num_rows = 3;
  options.num_columns = 3;
  options.shear_stiffness = 0;
  options.pins = ClothPins::kFirstRow;
  SpringModelDescription description;
  std::string error;
  ASSERT_TRUE(MakeClothDescription(options, &description, &error)) << error;
  const SpringModel model = BuildOrDie(description);
  EXPECT_EQ(model.num_springs(), 12);
  EXPECT_EQ(model.num_free_particles(), 6);
}

// Builds `description` into a model that already holds a chain, expects failure with every
// fragment of `expected` in the message, and checks that the model was not touched.
void ExpectRejected(const SpringModelDescription& description,
                    const std::vector<std::string>& expected) {
  SpringModelDescription chain;
  std::string error;
  ASSERT_TRUE(MakeChainDescription({}, &chain, &error)) << error;
  SpringModel model = BuildOrDie(chain);
  const int num_particles = model.num_particles();
  EXPECT_FALSE(SpringModel::Build(description, &model, &error));
  for (const std::string& fragment : expected) {
    EXPECT_NE(error.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << error;
  }
  EXPECT_EQ(model.num_particles(), num_particles);
  EXPECT_EQ(model.num_springs(), num_particles - 1);
}

SpringModelDescription TwoParticles() {
  SpringModelDescription description;
  description.particles.resize(2);
  description.particles[1].position = Vector3(0, -0.1, 0);
  description.springs.push_back({0, 1, 100, 0.1});
  return description;
}

TEST(SpringModelTest, BadDescriptionsAreRejectedWithTheFieldNamedAndTheModelUntouched) {
  SpringModelDescription description = TwoParticles();
  description.particles[1].mass = 0;
  ExpectRejected(description, {"particles[1].mass: value 0 is out of range (> 0 kg)"});
  description = TwoParticles();
  description.springs[0].stiffness = -1;
  ExpectRejected(description, {"springs[0].stiffness: value -1 is out of range (> 0 N/m)"});
  description = TwoParticles();
  description.springs[0].rest_length = 0;
  ExpectRejected(description, {"springs[0].rest_length", "> 0 m"});
  description = TwoParticles();
  description.springs[0].b = 2;
  ExpectRejected(description, {"springs[0].b: value 2 is out of range ([0, 1])"});
  description = TwoParticles();
  description.springs[0].b = 0;
  ExpectRejected(description, {"springs[0].b", "!= a"});
  description = TwoParticles();
  description.mass_damping = -0.5;
  ExpectRejected(description, {"mass_damping: value -0.5", ">= 0 1/s"});
  description = TwoParticles();
  description.particles[0].position.x() = std::numeric_limits<double>::quiet_NaN();
  ExpectRejected(description, {"particles[0].position", "finite"});
}

TEST(SpringModelTest, BadShapeOptionsAreRejectedWithTheFieldNamed) {
  SpringModelDescription description;
  description.particles.resize(1);
  std::string error;
  ChainOptions chain;
  chain.num_particles = 1;
  EXPECT_FALSE(MakeChainDescription(chain, &description, &error));
  EXPECT_EQ(error, "chain.num_particles: value 1 is out of range (>= 2)");
  chain = {};
  chain.direction = Vector3::Zero();
  EXPECT_FALSE(MakeChainDescription(chain, &description, &error));
  EXPECT_NE(error.find("chain.direction"), std::string::npos) << error;
  ClothOptions cloth;
  cloth.structural_stiffness = 0;
  EXPECT_FALSE(MakeClothDescription(cloth, &description, &error));
  EXPECT_EQ(error, "cloth.structural_stiffness: value 0 is out of range (> 0 N/m)");
  cloth = {};
  cloth.num_columns = 1;
  EXPECT_FALSE(MakeClothDescription(cloth, &description, &error));
  EXPECT_EQ(error, "cloth.num_columns: value 1 is out of range (>= 2)");
  EXPECT_EQ(description.particles.size(), 1u);  // untouched
}

}  // namespace
}  // namespace springs
