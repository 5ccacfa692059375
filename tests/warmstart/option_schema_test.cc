// Declared options: validation with conditions, command-line text, choices from enums, included
// sub-schemas and the shared message shapes.
#include "warmstart/option_schema.h"

#include <gtest/gtest.h>

namespace warmstart {
namespace {

enum class Mode { kFast, kExact };
const char* ModeToString(Mode mode) { return mode == Mode::kFast ? "fast" : "exact"; }

struct Inner {
  double tolerance = 1e-3;
};
struct Options {
  Mode mode = Mode::kFast;
  int budget = 10;
  bool verbose = false;
  Inner inner;
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();
};

const OptionSchema<Inner>& InnerSchema() {
  static const OptionSchema<Inner> schema = [] {
    OptionSchema<Inner> s;
    s.Number("tolerance", NumberRange::Open(0, 1), "", [](Inner& i) -> double& { return i.tolerance; });
    return s;
  }();
  return schema;
}

const OptionSchema<Options>& Schema() {
  static const OptionSchema<Options> schema = [] {
    OptionSchema<Options> s;
    s.Choice<Mode>("mode", {Mode::kFast, Mode::kExact}, ModeToString,
                   [](Options& o) -> Mode& { return o.mode; });
    s.Integer("budget", 1, 100, [](Options& o) -> int& { return o.budget; })
        .When([](const Options& o) { return o.mode == Mode::kFast; }, "mode fast");
    s.Boolean("verbose", [](Options& o) -> bool& { return o.verbose; });
    s.Include(InnerSchema(), [](Options& o) -> Inner& { return o.inner; },
              [](const Options& o) { return o.mode == Mode::kExact; });
    s.Vector3("direction", "m", [](Options& o) -> Eigen::Vector3d& { return o.direction; });
    return s;
  }();
  return schema;
}

TEST(OptionSchemaTest, ValidatesOnlyWhatApplies) {
  Options options;
  std::string error;
  EXPECT_TRUE(Schema().Validate(options, "x.", &error)) << error;
  options.inner.tolerance = 5;  // included fields apply only in mode exact
  EXPECT_TRUE(Schema().Validate(options, "x.", &error)) << error;
  options.mode = Mode::kExact;
  EXPECT_FALSE(Schema().Validate(options, "x.", &error));
  EXPECT_EQ(error, "x.tolerance: value 5 is out of range ((0, 1))");
  options.inner.tolerance = 0.5;
  options.budget = 0;  // not used in mode exact
  EXPECT_TRUE(Schema().Validate(options, "x.", &error)) << error;
  options.mode = Mode::kFast;
  EXPECT_FALSE(Schema().Validate(options, "x.", &error));
  EXPECT_EQ(error, "x.budget: value 0 is out of range ([1, 100], an integer)");
  EXPECT_EQ(Schema().Find("budget")->condition_text, "mode fast");
  options.budget = 5;
  options.direction.x() = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(Schema().Validate(options, "", &error));
  EXPECT_NE(error.find("direction"), std::string::npos) << error;
}

TEST(OptionSchemaTest, SetFromTextChecksTypeRangeAndChoicesAndChangesNothingOnError) {
  Options options;
  std::string error;
  EXPECT_TRUE(Schema().SetFromText("budget", "42", "--budget", &options, &error)) << error;
  EXPECT_EQ(options.budget, 42);
  EXPECT_FALSE(Schema().SetFromText("budget", "4.5", "--budget", &options, &error));
  EXPECT_EQ(error, "--budget: value '4.5' is out of range ([1, 100], an integer)");
  EXPECT_FALSE(Schema().SetFromText("budget", "abc", "--budget", &options, &error));
  EXPECT_EQ(options.budget, 42);
  EXPECT_FALSE(Schema().SetFromText("mode", "slow", "--mode", &options, &error));
  EXPECT_EQ(error, "--mode: value \"slow\" is not allowed (allowed: fast, exact)");
  EXPECT_TRUE(Schema().SetFromText("mode", "exact", "--mode", &options, &error));
  EXPECT_EQ(options.mode, Mode::kExact);
  EXPECT_TRUE(Schema().SetFromText("tolerance", "0.25", "--tolerance", &options, &error));
  EXPECT_EQ(options.inner.tolerance, 0.25);
  EXPECT_FALSE(Schema().SetFromText("verbose", "yes", "--verbose", &options, &error));
  EXPECT_FALSE(Schema().SetFromText("nothing", "1", "--nothing", &options, &error));
}

TEST(OptionSchemaTest, RangesAndNumbersReadAsTheMessagesSayThem) {
  EXPECT_EQ(NumberRange::Positive().Text(), "> 0");
  EXPECT_EQ(NumberRange::NonNegative().Text(), ">= 0");
  EXPECT_EQ(NumberRange::HalfOpen(0, 1).Text(), "[0, 1)");
  EXPECT_EQ(NumberRange::Any().Text(), "any finite number");
  EXPECT_FALSE(NumberRange::Any().Contains(std::numeric_limits<double>::quiet_NaN()));
  EXPECT_TRUE(NumberRange::Closed(-1, 1).Contains(1));
  EXPECT_FALSE(NumberRange::HalfOpen(-1, 1).Contains(1));
  EXPECT_EQ(FormatNumber(1e-6), "1e-06");
  EXPECT_EQ(FormatNumber(1000), "1000");
  EXPECT_EQ(FormatNumber(0.1), "0.1");
  EXPECT_EQ(Schema().Find("direction")->AllowedText(), "3 finite numbers in m");
}

}  // namespace
}  // namespace warmstart
