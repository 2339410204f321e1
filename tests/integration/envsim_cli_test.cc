// The envsim command line as a user runs it: a real process, its stdout,
// stderr and exit code.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace {

namespace fs = std::filesystem;
const std::string kEnvsim = std::string(TAG_BINARY_DIR) + "/services/envsim/envsim";

struct Result {
  int code;
  std::string out;
};

Result RunEnvsim(const std::string& args) {
  const std::string cmd = kEnvsim + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  while (size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

fs::path TempDirPath() {
  return fs::temp_directory_path() / ("tag_cli_" + std::to_string(::getpid()));
}

fs::path TempDir() {
  fs::path d = TempDirPath();
  fs::create_directories(d);
  return d;
}

// This process's scratch folder goes when its tests are done (CTest runs
// each test in a process of its own).
class RemoveTempDir : public ::testing::Environment {
 public:
  void TearDown() override { fs::remove_all(TempDirPath()); }
};
const ::testing::Environment* const kRemoveTempDir =
    ::testing::AddGlobalTestEnvironment(new RemoveTempDir);

TEST(EnvsimCliTest, EvaluatePrintsTheSpecKeys) {
  const fs::path snap = TempDir() / "ok.json";
  std::ofstream(snap) << R"({"scenario": "rural", "uavs": [{"pos": [400, 400, 90],
      "vel": [1, 2, 0], "alive": true}], "users": [[410, 400], [900, 900]]})";
  const Result r = RunEnvsim("evaluate --snapshot " + snap.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["serving"].size(), 2u);
  EXPECT_EQ(j["handoffs"], 0);
  EXPECT_TRUE(j.contains("energy_efficiency_bps_per_w"));
}

TEST(EnvsimCliTest, MalformedSnapshotExitsNonZeroNamingTheField) {
  const fs::path snap = TempDir() / "bad.json";
  std::ofstream(snap) << R"({"scenario": "urban", "uavs": [{"pos": [400, 400, 150],
      "vel": [0, 0, 0], "alive": true}], "users": [[1, 2]]})";
  Result r = RunEnvsim("evaluate --snapshot " + snap.string());
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("uavs[0].pos[2]"), std::string::npos) << r.out;
  std::ofstream(snap) << "{not json";
  r = RunEnvsim("evaluate --snapshot " + snap.string());
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("not valid JSON"), std::string::npos) << r.out;
  r = RunEnvsim("evaluate --snapshot /nonexistent.json");
  EXPECT_NE(r.code, 0);
}

TEST(EnvsimCliTest, RunWritesTheRunFolder) {
  const fs::path dir = TempDir() / "run";
  fs::remove_all(dir);
  const Result r = RunEnvsim("run --scenario suburban --controller kmeans --episodes 2 --quiet "
                       "--set episode.slots=30 --seed 5 --run-dir " + dir.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(dir / "config.yaml"));
  EXPECT_TRUE(fs::is_directory(dir / "checkpoints"));
  EXPECT_TRUE(fs::is_directory(dir / "logs"));
  std::ifstream metrics(dir / "metrics.csv");
  std::string header, row;
  std::getline(metrics, header);
  EXPECT_EQ(header.rfind("episode,method,scenario,phase,seed,reward,coverage,jain,handoffs,"
                         "energy_efficiency_bps_per_w,sum_rate_bps,min_rate_bps,alive_uavs_end,"
                         "policy_version,wall_time_s", 0), 0u) << header;
  int rows = 0;
  while (std::getline(metrics, row)) {
    EXPECT_EQ(row.find("e+"), std::string::npos) << "exponent in " << row;
    EXPECT_EQ(row.find("e-"), std::string::npos) << "exponent in " << row;
    ++rows;
  }
  EXPECT_EQ(rows, 2);
  std::ifstream trace(dir / "trace.csv");
  int lines = 0;
  for (std::string l; std::getline(trace, l);) ++lines;
  EXPECT_EQ(lines, 1 + 2 * 30);
}

TEST(EnvsimCliTest, BadFlagsAndConfigKeysAreRefused) {
  Result r = RunEnvsim("run --controller wizard");
  EXPECT_NE(r.code, 0);
  r = RunEnvsim("run --set uav.cont=3 --run-dir " + (TempDir() / "x").string());
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("uav.cont"), std::string::npos) << r.out;
  // Each error on a line of its own, and a count's range in words a user acts on.
  EXPECT_EQ(r.out.back(), '\n') << r.out;
  r = RunEnvsim("run --episodes 0");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("--episodes: Value 0 not in range 1 to 1000000000\n"), std::string::npos)
      << r.out;
}

TEST(EnvsimCliTest, BadPolicyRunsAreRefusedBeforeAnythingIsWritten) {
  const fs::path dir = TempDir();
  const fs::path junk = dir / "junk.tagw";
  std::ofstream(junk) << "not weights";
  const std::string out = (dir / "policy_run").string();
  Result r = RunEnvsim("run --policy " + junk.string() + " --run-dir " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("--policy needs --method"), std::string::npos) << r.out;
  r = RunEnvsim("run --policy " + junk.string() + " --method qmix --run-dir " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("junk.tagw"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("policy blob: truncated"), std::string::npos) << r.out;
  r = RunEnvsim("run --policy " + (dir / "missing.tagw").string() + " --method qmix --run-dir " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("cannot read policy file"), std::string::npos) << r.out;
  r = RunEnvsim("run --controller kmeans --method tag-mappo --run-dir " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
