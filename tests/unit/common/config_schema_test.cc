#include "common/config_schema.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

namespace tag {
namespace {

struct Demo {
  double rate = 1.5;
  int count = 3;
  bool on = false;
  std::string mode = "a";
};

ConfigSchema DemoSchema(Demo& d) {
  ConfigSchema s;
  s.AddDouble("group.rate", &d.rate, 0.0, 10.0, "a rate");
  s.AddInt("group.count", &d.count, 1, 5, "a count");
  s.AddBool("on", &d.on, "a switch");
  s.AddEnum("mode", &d.mode, {"a", "b"}, "a mode");
  return s;
}

enum class Shape { kRound, kSquare };

TEST(ConfigSchemaTest, ATypedEnumIsSetAndPrintedByName) {
  Shape shape = Shape::kRound;
  ConfigSchema s;
  s.AddEnum("shape", &shape, {{Shape::kRound, "round"}, {Shape::kSquare, "square"}}, "a shape");
  ASSERT_TRUE(s.Override("shape=square").ok());
  EXPECT_EQ(shape, Shape::kSquare);
  EXPECT_EQ(s.ToYaml(), "shape: square  # a shape\n");
  ASSERT_TRUE(s.ApplyYaml(YAML::Load("shape: round")).ok());
  EXPECT_EQ(shape, Shape::kRound);
  // A name that is not one of them: the error names the key and the names,
  // and the field keeps its value.
  Status st = s.Set("shape", "oval");
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "config key 'shape': 'oval' is not one of {round, square}");
  EXPECT_EQ(shape, Shape::kRound);
  EXPECT_NE(s.HelpTable().find("| `shape` | round | round / square | a shape |"), std::string::npos)
      << s.HelpTable();
  shape = static_cast<Shape>(7);  // set in code to a value with no name
  EXPECT_FALSE(s.Validate().ok());
}

TEST(ConfigSchemaTest, AppliesNestedYaml) {
  Demo d;
  ConfigSchema s = DemoSchema(d);
  ASSERT_TRUE(s.ApplyYaml(YAML::Load("group: {rate: 2.5, count: 4}\non: true\nmode: b")).ok());
  EXPECT_DOUBLE_EQ(d.rate, 2.5);
  EXPECT_EQ(d.count, 4);
  EXPECT_TRUE(d.on);
  EXPECT_EQ(d.mode, "b");
}

TEST(ConfigSchemaTest, UnknownKeyIsNamed) {
  Demo d;
  Status st = DemoSchema(d).ApplyYaml(YAML::Load("group: {rte: 2.5}"));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("'group.rte'"), std::string::npos) << st.message();
}

TEST(ConfigSchemaTest, WrongTypeIsNamed) {
  Demo d;
  Status st = DemoSchema(d).ApplyYaml(YAML::Load("group: {count: 2.5}"));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("'group.count'"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("integer"), std::string::npos) << st.message();
  st = DemoSchema(d).ApplyYaml(YAML::Load("on: maybe"));
  EXPECT_FALSE(st.ok());
  st = DemoSchema(d).ApplyYaml(YAML::Load("group: {rate: [1, 2]}"));
  EXPECT_FALSE(st.ok());
}

TEST(ConfigSchemaTest, OutOfRangeIsNamed) {
  Demo d;
  Status st = DemoSchema(d).ApplyYaml(YAML::Load("group: {rate: 11}"));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("'group.rate'"), std::string::npos);
  EXPECT_NE(st.message().find("outside"), std::string::npos);
  EXPECT_FALSE(DemoSchema(d).ApplyYaml(YAML::Load("mode: c")).ok());
  EXPECT_FALSE(DemoSchema(d).ApplyYaml(YAML::Load("group: {rate: .nan}")).ok());
}

TEST(ConfigSchemaTest, ValuesThatAreNotValidYamlAreErrorsNotCrashes) {
  // A double-quoted scalar with an unknown escape (a config_fuzz find).
  Demo d;
  ConfigSchema s = DemoSchema(d);
  Status st = s.Override("group.rate=\"\\q\"");
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("'group.rate'"), std::string::npos) << st.message();
  st = s.Override("mode='b");
  EXPECT_FALSE(st.ok());
  EXPECT_TRUE(DemoSchema(d).ApplyYaml(YAML::Load("mode: \"b\"")).ok());
  EXPECT_EQ(d.mode, "b");
}

TEST(ConfigSchemaTest, NonScalarKeysAreErrorsNotCrashes) {
  // ":\n ? :" - a complex key inside a mapping (a config_fuzz find).
  Demo d;
  EXPECT_FALSE(DemoSchema(d).ApplyYaml(YAML::Load(":\n ? :")).ok());
  EXPECT_FALSE(DemoSchema(d).ApplyYaml(YAML::Load("group:\n  ? [a, b]\n  : 1")).ok());
}

TEST(ConfigSchemaTest, AFileThatCannotBeReadIsNamed) {
  Demo d;
  Status st = DemoSchema(d).ApplyYamlFile("/nonexistent/demo.yaml");
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "cannot read config file '/nonexistent/demo.yaml'");
  EXPECT_EQ(d.rate, 1.5);  // nothing applied
}

TEST(ConfigSchemaTest, OverridesAndValidate) {
  Demo d;
  ConfigSchema s = DemoSchema(d);
  ASSERT_TRUE(s.Override("group.rate=7").ok());
  EXPECT_DOUBLE_EQ(d.rate, 7);
  EXPECT_FALSE(s.Override("group.rate").ok());
  EXPECT_FALSE(s.Override("nope=1").ok());
  d.count = 99;
  EXPECT_FALSE(s.Validate().ok());
}

TEST(ConfigSchemaTest, ToYamlRoundTrips) {
  Demo d;
  d.rate = 0.1;  // not exactly representable: needs full precision
  d.count = 2;
  d.mode = "b";
  const std::string yaml = DemoSchema(d).ToYaml();
  Demo e;
  ASSERT_TRUE(DemoSchema(e).ApplyYaml(YAML::Load(yaml)).ok()) << yaml;
  EXPECT_EQ(e.rate, d.rate);
  EXPECT_EQ(e.count, 2);
  EXPECT_EQ(e.mode, "b");
}

}  // namespace
}  // namespace tag
