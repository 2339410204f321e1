#include "services/envsim/env/snapshot.h"

#include <gtest/gtest.h>

namespace tag::envsim {
namespace {

using json = nlohmann::json;

json Valid() {
  return json::parse(R"({"scenario": "urban",
    "uavs": [{"pos": [300, 300, 100], "vel": [0, 0, 0], "alive": true},
             {"pos": [700, 700, 100], "vel": [10, 0, 0], "alive": false}],
    "users": [[300, 310], [500, 505], [700, 690]],
    "prev_serving": [1, 0, 2]})");
}

TEST(SnapshotTest, EvaluatesTheSpecKeys) {
  const SimConfig cfg = *ScenarioPreset("urban");
  StatusOr<Snapshot> s = ParseSnapshot(Valid(), cfg);
  ASSERT_TRUE(s.ok()) << s.status().message();
  const json out = EvaluateSnapshot(*s, cfg);
  for (const char* key : {"serving", "sinr_db", "rate_bps", "load", "sum_rate_bps", "coverage",
                          "jain", "min_rate_bps", "handoffs", "uav_fly_power_w", "total_power_w",
                          "energy_efficiency_bps_per_w", "reward"})
    EXPECT_TRUE(out.contains(key)) << key;
  EXPECT_EQ(out["serving"], json::parse("[1, 0, 0]"));  // UAV 2 failed: user 3 falls to the GBS
  EXPECT_EQ(out["load"], json::parse("[2, 1, 0]"));
  EXPECT_EQ(out["handoffs"], 1);
  EXPECT_EQ(out["uav_fly_power_w"][1], 0.0);
  EXPECT_NEAR(out["uav_fly_power_w"][0].get<double>(), 168.4842, 1e-9);
  EXPECT_NEAR(out["total_power_w"].get<double>(), 168.4842 + 5 + 20, 1e-9);
}

struct BadCase {
  std::string name;
  std::function<void(json&)> mutate;
  std::string field;  // must appear in the error
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class MalformedSnapshotTest : public ::testing::TestWithParam<BadCase> {};

TEST_P(MalformedSnapshotTest, ErrorNamesTheField) {
  json j = Valid();
  GetParam().mutate(j);
  StatusOr<Snapshot> s = ParseSnapshot(j, *ScenarioPreset("urban"));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find(GetParam().field), std::string::npos)
      << s.status().message();
}

INSTANTIATE_TEST_SUITE_P(
    Cases, MalformedSnapshotTest,
    ::testing::Values(
        BadCase{"MissingUsers", [](json& j) { j.erase("users"); }, "users"},
        BadCase{"MissingScenario", [](json& j) { j.erase("scenario"); }, "scenario"},
        BadCase{"UnknownScenario", [](json& j) { j["scenario"] = "moon"; }, "scenario"},
        BadCase{"MissingAlive", [](json& j) { j["uavs"][1].erase("alive"); }, "uavs[1].alive"},
        BadCase{"ShortPos", [](json& j) { j["uavs"][0]["pos"] = {1, 2}; }, "uavs[0].pos"},
        BadCase{"AboveCorridor", [](json& j) { j["uavs"][1]["pos"][2] = 130; }, "uavs[1].pos[2]"},
        BadCase{"OutsideArea", [](json& j) { j["users"][2][0] = 1200; }, "users[2][0]"},
        BadCase{"NotANumber", [](json& j) { j["uavs"][0]["vel"][1] = "fast"; }, "uavs[0].vel[1]"},
        BadCase{"AliveNotBool", [](json& j) { j["uavs"][0]["alive"] = 1; }, "uavs[0].alive"},
        BadCase{"PrevWrongLength", [](json& j) { j["prev_serving"] = {0, 1}; }, "prev_serving"},
        BadCase{"PrevBadNode", [](json& j) { j["prev_serving"][0] = 5; }, "prev_serving[0]"},
        BadCase{"UserNotPair", [](json& j) { j["users"][1] = {1, 2, 3}; }, "users[1]"},
        BadCase{"UavsNotArray", [](json& j) { j["uavs"] = 4; }, "uavs"}),
    [](const auto& info) { return info.param.name; });

TEST(SnapshotTest, NanIsRefused) {
  // JSON has no NaN literal; nlohmann parses it only from a double.
  json j = Valid();
  j["uavs"][0]["pos"][0] = std::nan("");
  StatusOr<Snapshot> s = ParseSnapshot(j, *ScenarioPreset("urban"));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("uavs[0].pos[0]"), std::string::npos);
}

}  // namespace
}  // namespace tag::envsim
