#include "services/envsim/env/sim_config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace tag::envsim {
namespace {

// A YAML file in the temp directory, removed when it goes out of scope.
class TempYaml {
 public:
  TempYaml(const std::string& name, const std::string& text)
      : path_((std::filesystem::temp_directory_path() /
               ("tag_cfg_" + std::to_string(::getpid()) + "_" + name))
                  .string()) {
    std::ofstream(path_) << text;
  }
  ~TempYaml() { std::filesystem::remove(path_); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

TEST(SimConfigTest, AnUnreadableOrInvalidFileIsNamedInTheError) {
  const std::string missing = "/nonexistent/tag_cfg.yaml";
  StatusOr<SimConfig> none = LoadSimConfig(missing, {}, "");
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().message(), "cannot read config file '" + missing + "'");

  const TempYaml file("bad.yaml", "users: {count: [140\n");
  const std::string& bad = file.path();
  StatusOr<SimConfig> invalid = LoadSimConfig(bad, {}, "");
  ASSERT_FALSE(invalid.ok());
  const std::string prefix = "config file '" + bad + "' is not valid YAML: ";
  EXPECT_EQ(invalid.status().message().substr(0, prefix.size()), prefix)
      << invalid.status().message();
}

TEST(SimConfigTest, ScenarioPresetsOfTheSpec) {
  const SimConfig u = *ScenarioPreset("urban");
  EXPECT_EQ(u.channel.los_a, 12.08);
  EXPECT_EQ(u.users.cluster_sigma_m, 50.0);
  const SimConfig s = *ScenarioPreset("suburban");
  EXPECT_EQ(s.channel.los_b, 0.16);
  EXPECT_EQ(s.users.cluster_sigma_m, 100.0);
  const SimConfig r = *ScenarioPreset("rural");
  EXPECT_EQ(r.users.distribution, UserDistribution::kUniform);
  EXPECT_EQ(r.channel.eta_nlos_db, 21.0);
  EXPECT_FALSE(ScenarioPreset("desert").ok());
}

TEST(SimConfigTest, FileScenarioSelectsPresetAndKeysOverride) {
  const TempYaml file("a.yaml", "scenario: rural\nchannel:\n  eta_los_db: 0.5\n");
  StatusOr<SimConfig> cfg = LoadSimConfig(file.path());
  ASSERT_TRUE(cfg.ok()) << cfg.status().message();
  EXPECT_EQ(cfg->channel.los_a, 4.88);
  EXPECT_EQ(cfg->channel.eta_los_db, 0.5);
  EXPECT_EQ(cfg->users.distribution, UserDistribution::kUniform);
}

TEST(SimConfigTest, OverridesApplyLast) {
  StatusOr<SimConfig> cfg = LoadSimConfig("", {"uav.count=6", "reward.handoff_weight=0.2"});
  ASSERT_TRUE(cfg.ok());
  EXPECT_EQ(cfg->uav.count, 6);
  EXPECT_EQ(cfg->reward.handoff_weight, 0.2);
}

TEST(SimConfigTest, ScenarioOverrideSelectsThePreset) {
  StatusOr<SimConfig> cfg = LoadSimConfig("", {"scenario=suburban"});
  ASSERT_TRUE(cfg.ok()) << cfg.status().message();
  EXPECT_EQ(cfg->scenario, "suburban");
  EXPECT_EQ(cfg->channel.los_a, 9.61);
}

TEST(SimConfigTest, FailureCountsAreChecked) {
  auto error = [](std::vector<std::string> sets) {
    StatusOr<SimConfig> c = LoadSimConfig("", sets, "urban");
    return c.ok() ? std::string("ok") : c.status().message();
  };
  EXPECT_EQ(error({"failure.count=5"}), "config: failure.count (5) exceeds uav.count (4)");
  EXPECT_EQ(error({"failure.count=4"}), "ok");
  EXPECT_EQ(error({"uav.active_min=5"}), "config: uav.active_min (5) exceeds uav.count (4)");
  EXPECT_EQ(error({"failure.count=2", "failure.share=0.5"}),
            "config: give failure.count or failure.share, not both");
  EXPECT_EQ(error({"failure.mode=scheduled", "failure.uav=1", "failure.count=2"}),
            "config: failure.uav names one UAV: with more than one failure they are drawn (failure.uav -1)");
  EXPECT_EQ(error({"failure.mode=scheduled", "failure.staggered=true"}),
            "config: failure.staggered needs failure.mode random (a window to draw the slots in)");
  EXPECT_EQ(FailureCount(FailureConfig{.share = 0.25}, 4), 1);
  EXPECT_EQ(FailureCount(FailureConfig{.share = 0.25}, 8), 2);
  EXPECT_EQ(FailureCount(FailureConfig{.share = 0.5}, 16), 8);
  EXPECT_EQ(FailureCount(FailureConfig{.share = 0.1}, 4), 1);  // at least one
}

TEST(SimConfigTest, BadConfigsNameTheKey) {
  struct Bad {
    std::string yaml, key;
  };
  const std::vector<Bad> cases = {
      {"uav:\n  cont: 4\n", "uav.cont"},                         // unknown key
      {"uav:\n  count: four\n", "uav.count"},                    // wrong type
      {"channel:\n  gbs_pathloss_exponent: 40\n", "channel.gbs_pathloss_exponent"},  // range
      {"failure:\n  mode: sometimes\n", "failure.mode"},         // bad enum
      {"uav:\n  min_altitude_m: 150\n", "uav.min_altitude_m"},   // cross-field
      {"scenario: desert\n", "scenario"},
      {"users: 140\n", "users"},                                  // section given as a value
  };
  for (const Bad& b : cases) {
    const TempYaml file("bad.yaml", b.yaml);
    StatusOr<SimConfig> cfg = LoadSimConfig(file.path());
    ASSERT_FALSE(cfg.ok()) << b.yaml;
    EXPECT_NE(cfg.status().message().find(b.key), std::string::npos)
        << "'" << cfg.status().message() << "' does not name " << b.key;
  }
  EXPECT_FALSE(LoadSimConfig("/nonexistent/x.yaml").ok());
  EXPECT_FALSE(LoadSimConfig(TempYaml("broken.yaml", "uav: [1, 2\n").path()).ok());
}

TEST(SimConfigTest, ResolvedYamlLoadsBackIdentically) {
  SimConfig cfg = *ScenarioPreset("suburban");
  cfg.uav.count = 5;
  const TempYaml file("round.yaml", SimConfigToYaml(cfg));
  StatusOr<SimConfig> back = LoadSimConfig(file.path());
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(SimConfigToYaml(*back), SimConfigToYaml(cfg));
}

TEST(SimConfigTest, ShippedScenarioFilesEqualThePresets) {
  for (const std::string& name : ScenarioNames()) {
    const std::string path = std::string(TAG_SOURCE_DIR) + "/deploy/configs/" + name + ".yaml";
    StatusOr<SimConfig> cfg = LoadSimConfig(path);
    ASSERT_TRUE(cfg.ok()) << path << ": " << cfg.status().message();
    EXPECT_EQ(SimConfigToYaml(*cfg), SimConfigToYaml(*ScenarioPreset(name))) << path;
  }
}

}  // namespace
}  // namespace tag::envsim
