// The distributed service as users run it: real learner, envsim and actor
// processes over real Fast DDS (deploy/qos/local.xml: loopback UDP only),
// each test on its own DDS domain.  Every process a test starts, it stops by
// its PID.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <random>
#include <thread>
#include <utility>

#include "common/dds/dds.h"
#include "common/dds/topics.h"
#include "common/policy.h"
#include "messages.pb.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
const std::string kBin = TAG_BINARY_DIR;
const std::string kProfile = std::string(TAG_SOURCE_DIR) + "/deploy/qos/local.xml";

class Processes {
 public:
  ~Processes() {
    for (auto& [name, pid] : pids_) Kill(name, SIGKILL);
  }
  pid_t Start(const std::string& name, const std::vector<std::string>& args,
              const fs::path& log) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    pid_t pid = -1;
    const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    EXPECT_EQ(rc, 0) << "cannot start " << args[0];
    pids_[name] = pid;
    return pid;
  }
  // Waits for `name` to exit; its exit code, or -1 on timeout.
  int Wait(const std::string& name, double timeout_s) {
    const pid_t pid = pids_.at(name);
    const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < until) {
      int status = 0;
      if (waitpid(pid, &status, WNOHANG) == pid) {
        pids_.erase(name);
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return -1;
  }
  // Sends `sig` and leaves the process running (SIGSTOP, SIGCONT).
  void Signal(const std::string& name, int sig) {
    if (auto it = pids_.find(name); it != pids_.end()) kill(it->second, sig);
  }
  void Kill(const std::string& name, int sig) {
    auto it = pids_.find(name);
    if (it == pids_.end()) return;
    kill(it->second, sig);
    int status;
    waitpid(it->second, &status, 0);
    pids_.erase(it);
  }

 private:
  std::map<std::string, pid_t> pids_;
};

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool WaitFor(const fs::path& log, const std::string& needle, double timeout_s) {
  const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < until) {
    if (Slurp(log).find(needle) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

// A CSV's rows as column maps.
std::vector<std::map<std::string, std::string>> Csv(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) header.push_back(c);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::map<std::string, std::string> row;
    size_t i = 0;
    for (std::string c; std::getline(ls, c, ',') && i < header.size(); ++i) row[header[i]] = c;
    rows.push_back(row);
  }
  return rows;
}

std::vector<std::map<std::string, std::string>> Metrics(const fs::path& run) {
  return Csv(run / "metrics.csv");
}

// One column of metrics.csv, episode by episode.
std::vector<std::string> MetricsColumn(const fs::path& run, const std::string& column) {
  std::vector<std::string> out;
  for (const auto& row : Metrics(run)) out.push_back(row.at(column));
  return out;
}

class DistributedTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("tag_dist_" + std::to_string(getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // A domain of this test alone (Fast DDS blackbox tests' GET_PID() % 230 idea).
    domain_ = std::to_string(static_cast<int>((getpid() + counter_++ * 37) % 200) + 20);
  }
  std::vector<std::string> Dds() const {
    return {"--domain", domain_, "--profile", profiles_.empty() ? kProfile : profiles_.at(role_)};
  }
  std::vector<std::string> With(std::vector<std::string> a, const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  }
  void StartLearner(int episodes, const std::vector<std::string>& sim,
                    const std::vector<std::string>& extra = {}) {
    role_ = "learner";
    procs_.Start("learner",
                 With(With({kBin + "/services/learner/learner", "--run-dir", (dir_ / "run").string(),
                            "--episodes", std::to_string(episodes), "--envs", "2",
                            "--checkpoint-every", "1"},
                           With(sim, extra)),
                      Dds()),
                 dir_ / "learner.log");
  }
  void StartEnvsim(const std::vector<std::string>& sim, const std::vector<std::string>& extra = {}) {
    role_ = "envsim";
    procs_.Start("envsim",
                 With(With(With({kBin + "/services/envsim/envsim_node", "--envs", "2"}, sim), extra),
                      Dds()),
                 dir_ / "envsim.log");
  }
  void StartActor(int k, const std::vector<std::string>& extra = {}) {
    role_ = "actor";
    procs_.Start("actor" + std::to_string(k),
                 With(With({kBin + "/services/actor/actor", "--agent", std::to_string(k)}, extra),
                      Dds()),
                 dir_ / ("actor" + std::to_string(k) + ".log"));
  }
  // Once the learner is done: envsim's exit, then from its summary line how
  // many UAVs it failed for a lost liveliness and for an actor never heard.
  std::pair<std::string, std::string> EnvsimFailures() {
    EXPECT_EQ(procs_.Wait("envsim", 10), 0) << "envsim did not shut down with the learner";
    const std::string log = Slurp(dir_ / "envsim.log");
    std::smatch m;
    if (!std::regex_search(log, m, std::regex(R"((\d+) liveliness failures, (\d+) never heard)"))) {
      ADD_FAILURE() << "no summary line in envsim's log:\n" << log;
      return {};
    }
    return {m[1].str(), m[2].str()};
  }
  // The runs compared byte for byte with tag_learn train: 20-slot episodes,
  // seed 3, random failures on (death masking is in it too).
  static inline const std::vector<std::string> kTwinSim = {"--set", "episode.slots=20"};
  static inline const std::vector<std::string> kTwinSeed = {"--seed", "3"};
  void StartLearnerOfTheTwin(int episodes) { StartLearner(episodes, kTwinSim, kTwinSeed); }
  // The learner, envsim (no slot may miss its deadline) and 4 actors.
  void StartTheTwinService(int episodes) {
    StartLearnerOfTheTwin(episodes);
    StartEnvsim(kTwinSim, With(kTwinSeed, {"--action-timeout", "30"}));
    for (int k = 0; k < 4; ++k) StartActor(k, kTwinSeed);
  }
  // tag_learn train with the twin's settings (2 environments, `episodes`
  // episodes) into dir_/inprocess; the distributed run in dir_/run must equal
  // it: metrics.csv but the wall time, train.csv but the timings, the final
  // weights byte for byte.
  void ExpectTheInProcessRunsTwin(int episodes);
  void TearDown() override {
    for (int k = 0; k < 16; ++k) procs_.Kill("actor" + std::to_string(k), SIGTERM);
    procs_.Kill("actors0-3", SIGTERM);
    procs_.Kill("actors4-7", SIGTERM);
    procs_.Kill("envsim", SIGTERM);
    procs_.Kill("learner", SIGTERM);
    procs_.Kill("monitor", SIGTERM);
    if (!HasFailure()) fs::remove_all(dir_);
  }

  // Security: per-role profiles (empty: the plain local profile).
  std::map<std::string, std::string> profiles_;
  mutable std::string role_;
  static inline int counter_ = 0;
  fs::path dir_;
  std::string domain_;
  Processes procs_;
};

// The CPUs this process may run on, and the first it may not.
std::vector<int> AllowedCpus(int* first_refused) {
  cpu_set_t set;
  CPU_ZERO(&set);
  sched_getaffinity(0, sizeof(set), &set);
  std::vector<int> cpus;
  *first_refused = -1;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &set)) cpus.push_back(c);
    else if (*first_refused < 0) *first_refused = c;
  }
  return cpus;
}

TEST_F(DistributedTest, ShortTrainingRunCompletesAndTheWeightsVersionRises) {
  const std::vector<std::string> sim = {"--set", "episode.slots=20"};
  StartLearner(8, sim);
  StartEnvsim(sim);
  int refused = 0;
  const std::vector<int> cpus = AllowedCpus(&refused);
  ASSERT_FALSE(cpus.empty());
  // Pinned as run_local.py --actor-cpus spread pins them (the actor's --cpu).
  for (int k = 0; k < 4; ++k) StartActor(k, {"--cpu", std::to_string(cpus[k % cpus.size()])});
  ASSERT_EQ(procs_.Wait("learner", 120), 0) << Slurp(dir_ / "learner.log");
  EXPECT_EQ(procs_.Wait("envsim", 10), 0) << "envsim did not shut down with the learner";
  const auto rows = Metrics(dir_ / "run");
  ASSERT_EQ(rows.size(), 8u);
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].at("episode"), std::to_string(i));
    EXPECT_EQ(rows[i].at("policy_version"), std::to_string(i / 2));  // one update per 2 episodes
  }
  for (int k = 0; k < 4; ++k)
    EXPECT_TRUE(WaitFor(dir_ / ("actor" + std::to_string(k) + ".log"), "runs policy version 4", 5))
        << "actor " << k;
}

// Scale: 16 actor processes.  Fast DDS's default of 10 instances per reader
// made envsim reject the actions of the 6 agents whose keys came last, so
// every slot missed their deadline; common/dds raises the limit.
TEST_F(DistributedTest, SixteenUavsMissNoActionAndHaveAFiniteRoundTrip) {
  const std::vector<std::string> sim = {"--set", "uav.count=16", "--set", "episode.slots=20"};
  StartLearner(4, sim);
  StartEnvsim(sim);
  for (int k = 0; k < 16; ++k) StartActor(k, {"--agents", "16"});
  ASSERT_EQ(procs_.Wait("learner", 240), 0) << Slurp(dir_ / "learner.log");
  ASSERT_EQ(procs_.Wait("envsim", 10), 0) << "envsim did not shut down with the learner";
  const std::string log = Slurp(dir_ / "envsim.log");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(log, m, std::regex(R"((\d+) slots, (\d+) missed actions, .*round trip p50 (\d+) us, p99 (\d+) us)")))
      << log;
  EXPECT_EQ(m[1].str(), "40");  // 2 iterations of 20 slots
  EXPECT_EQ(m[2].str(), "0") << log;
  const long p50 = std::stol(m[3].str()), p99 = std::stol(m[4].str());
  std::printf("16 UAVs: obs -> action round trip p50 %ld us, p99 %ld us\n", p50, p99);
  EXPECT_GT(p50, 0);  // slots where every answer came (0: none did)
  EXPECT_LT(p99, 250000);  // a quarter of the 1 s deadline
  ASSERT_EQ(Metrics(dir_ / "run").size(), 4u);
}

// A CSV's lines with the named columns (timings) removed.
std::vector<std::string> CsvWithout(const fs::path& file, const std::set<std::string>& drop) {
  std::ifstream in(file);
  std::vector<std::string> out;
  std::vector<bool> keep;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cols;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
    if (keep.empty())
      for (const auto& c : cols) keep.push_back(!drop.count(c));
    std::string kept;
    for (size_t i = 0; i < cols.size(); ++i)
      if (i >= keep.size() || keep[i]) kept += cols[i] + ",";
    out.push_back(kept);
  }
  return out;
}

void DistributedTest::ExpectTheInProcessRunsTwin(int episodes) {
  procs_.Start("tag_learn",
               With({kBin + "/services/learner/tag_learn", "train", "--episodes",
                     std::to_string(episodes), "--envs", "2", "--run-dir",
                     (dir_ / "inprocess").string(), "--quiet"},
                    With(kTwinSim, kTwinSeed)),
               dir_ / "tag_learn.log");
  ASSERT_EQ(procs_.Wait("tag_learn", 120), 0) << Slurp(dir_ / "tag_learn.log");
  const auto distributed = CsvWithout(dir_ / "run" / "metrics.csv", {"wall_time_s"});
  ASSERT_EQ(distributed.size(), 1u + episodes);
  EXPECT_EQ(distributed, CsvWithout(dir_ / "inprocess" / "metrics.csv", {"wall_time_s"}));
  const std::set<std::string> timings = {"env_steps_per_s", "wall_time_s"};
  EXPECT_EQ(CsvWithout(dir_ / "run" / "train.csv", timings),
            CsvWithout(dir_ / "inprocess" / "train.csv", timings));
  const std::string weights = Slurp(dir_ / "run" / "policy.tagw");
  EXPECT_GT(weights.size(), 1000u);
  EXPECT_TRUE(weights == Slurp(dir_ / "inprocess" / "policy.tagw")) << "final weights differ";
}

TEST_F(DistributedTest, ASynchronousRunEqualsTheInProcessTrainerByteForByte) {
  // The service's learning is the algorithm's: the same episodes, actions,
  // rewards, updates and final weights as tag_learn train with the same
  // settings (random failures on, so death masking is in it too).
  StartTheTwinService(8);
  ASSERT_EQ(procs_.Wait("learner", 120), 0) << Slurp(dir_ / "learner.log");
  ExpectTheInProcessRunsTwin(8);
}

TEST_F(DistributedTest, ALateActorIsLeftOutOfTheLossesButNotRecordedAsDead) {
  // A deadline of 0 s: after slot 0 (which waits for the weights) every live
  // actor misses every slot and hovers.  Those samples give no loss, and
  // their UAVs stay alive for GAE and the critic.
  const std::vector<std::string> sim = {"--set", "episode.slots=20", "--set", "failure.mode=none"};
  StartLearner(4, sim);
  StartEnvsim(sim, {"--action-timeout", "0"});
  for (int k = 0; k < 4; ++k) StartActor(k);
  ASSERT_EQ(procs_.Wait("learner", 120), 0) << Slurp(dir_ / "learner.log");
  const auto updates = Csv(dir_ / "run" / "train.csv");
  ASSERT_EQ(updates.size(), 2u);
  for (const auto& u : updates) {
    EXPECT_EQ(u.at("samples"), "8");         // slot 0: 2 environments x 4 agents
    EXPECT_EQ(u.at("late_samples"), "152");  // slots 1..19: 19 x 2 x 4
  }
  for (const auto& row : Metrics(dir_ / "run")) EXPECT_EQ(row.at("alive_uavs_end"), "4");
}

// Weights of an actor architecture for K_U = 4 (the default: the MLP the
// actors run), every weight `value`.
tag::msg::Policy PolicyMessage(uint64_t version, float value,
                               const tag::PolicyArch& arch = tag::PolicyArch::Mlp(40, 11)) {
  tag::PolicyWeights w;
  w.arch = arch;
  w.version = version;
  for (const auto& [rows, cols] : w.arch.LayerShapes()) {
    w.weight.push_back(Eigen::MatrixXf::Constant(rows, cols, value));
    w.bias.push_back(Eigen::VectorXf::Zero(rows));
  }
  tag::msg::Policy p;
  p.set_version(version);
  p.set_blob(tag::EncodePolicyBlob(w));
  return p;
}

TEST_F(DistributedTest, AnActorRefusesOlderCorruptedAndOtherWeightsAndKeepsItsOwn) {
  StartActor(0);
  tag::dds::DdsContext learner;
  ASSERT_TRUE(learner.Init(std::stoi(domain_), kProfile, "tag-test-learner").ok());
  auto writer = learner.Writer(tag::topics::kPolicy, tag::dds::QosKind::kLatched);
  ASSERT_TRUE(writer);
  const fs::path log = dir_ / "actor0.log";
  // One at a time, each seen before the next: the positive control first.
  ASSERT_TRUE(writer->Write(0, PolicyMessage(5, 0.01f)));
  ASSERT_TRUE(WaitFor(log, "runs policy version 5", 30)) << Slurp(log);
  ASSERT_TRUE(writer->Write(0, PolicyMessage(3, 0.01f)));
  ASSERT_TRUE(WaitFor(log, "refused policy version 3: older than version 5 it runs", 10))
      << Slurp(log);
  tag::msg::Policy corrupted = PolicyMessage(7, 0.01f);
  corrupted.mutable_blob()->at(100) ^= 0x40;
  ASSERT_TRUE(writer->Write(0, corrupted));
  ASSERT_TRUE(WaitFor(log, "refused policy version 7: policy blob: checksum mismatch (keeping "
                           "version 5)", 10))
      << Slurp(log);
  tag::msg::Policy nan = PolicyMessage(8, std::nanf(""));
  ASSERT_TRUE(writer->Write(0, nan));
  ASSERT_TRUE(WaitFor(log, "refused policy version 8: policy blob: layer 0 holds NaN or Inf", 10))
      << Slurp(log);
  ASSERT_TRUE(writer->Write(0, PolicyMessage(9, 0.01f, tag::PolicyArch::Attention(40, 11))));
  ASSERT_TRUE(WaitFor(log, "refused policy version 9: policy blob: holds an attention policy", 10))
      << Slurp(log);
  procs_.Kill("actor0", SIGTERM);
  EXPECT_NE(Slurp(log).find("(1 policies adopted, 4 refused)"), std::string::npos) << Slurp(log);
}

TEST_F(DistributedTest, ActorRefusesACpuItMayNotRunOnByName) {
  int refused = -1;
  AllowedCpus(&refused);
  if (refused < 0) GTEST_SKIP() << "this process may run on every CPU the kernel can name";
  StartActor(0, {"--cpu", std::to_string(refused)});
  EXPECT_EQ(procs_.Wait("actor0", 20), 1);
  const std::string log = Slurp(dir_ / "actor0.log");
  EXPECT_NE(log.find("--cpu " + std::to_string(refused) + " is not a CPU this process may run on"),
            std::string::npos)
      << log;
}

// actor --agents-range: one process, a liveliness writer per UAV; SIGKILL of
// the process fails exactly its UAVs, and the other process's keep serving.
TEST_F(DistributedTest, AKilledActorProcessOfARangeFailsExactlyItsUavs) {
  const std::vector<std::string> sim = {"--set", "uav.count=8", "--set", "episode.slots=40",
                                        "--set", "failure.mode=none"};
  StartLearner(4, sim);
  StartEnvsim(sim, {"--fault", "5:2:20"});  // announce agent 5 at episode 2, slot 20
  role_ = "actor";
  for (const char* range : {"0-3", "4-7"})
    procs_.Start(std::string("actors") + range,
                 With({kBin + "/services/actor/actor", "--agents-range", range, "--agents", "8"},
                      Dds()),
                 dir_ / ("actors" + std::string(range) + ".log"));
  ASSERT_TRUE(WaitFor(dir_ / "envsim.log", "FAULT kill-actor 5", 120)) << Slurp(dir_ / "envsim.log");
  procs_.Kill("actors4-7", SIGKILL);
  ASSERT_EQ(procs_.Wait("learner", 120), 0) << Slurp(dir_ / "learner.log");
  const std::string log = Slurp(dir_ / "envsim.log");
  for (int k = 0; k < 8; ++k)
    EXPECT_EQ(log.find("actor " + std::to_string(k) + " lost liveliness") != std::string::npos,
              k >= 4)
        << "UAV " << k << "\n" << log;
  EXPECT_NE(log.find("0 missed actions, 0 stale, 0 bad, 4 liveliness failures"), std::string::npos)
      << log;
  const auto rows = Metrics(dir_ / "run");
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0].at("alive_uavs_end"), "8");  // before the kill
  EXPECT_EQ(rows[1].at("alive_uavs_end"), "8");
  EXPECT_EQ(rows[2].at("alive_uavs_end"), "4");  // the killed process's UAVs are down
  EXPECT_EQ(rows[3].at("alive_uavs_end"), "4");
}

TEST_F(DistributedTest, KilledActorFailsItsUavAndARestartedOneServesAgain) {
  // No random failures, so every missing UAV is the killed actor's.
  const std::vector<std::string> sim = {"--set", "episode.slots=60", "--set", "failure.mode=none"};
  StartLearner(40, sim);
  StartEnvsim(sim, {"--fault", "2:2:20"});  // announce episode 2, slot 20
  for (int k = 0; k < 4; ++k) StartActor(k);
  ASSERT_TRUE(WaitFor(dir_ / "envsim.log", "FAULT kill-actor 2", 60)) << Slurp(dir_ / "envsim.log");
  const auto killed = Clock::now();
  procs_.Kill("actor2", SIGKILL);
  ASSERT_TRUE(WaitFor(dir_ / "envsim.log", "actor 2 lost liveliness", 10));
  const double detect_s = std::chrono::duration<double>(Clock::now() - killed).count();
  // The UAV's liveliness lease is 0.5 s (the README's figure); the
  // log is polled every 20 ms: under 1 s, or detection is broken.
  EXPECT_LT(detect_s, 1.0);
  RecordProperty("failure_detection_s", std::to_string(detect_s));
  std::printf("failure detection after SIGKILL: %.3f s\n", detect_s);
  // Stay dead for the rest of this iteration and the next, then come back.
  ASSERT_TRUE(WaitFor(dir_ / "learner.log", "episode      6/40", 60));
  StartActor(2);
  ASSERT_EQ(procs_.Wait("learner", 180), 0) << Slurp(dir_ / "learner.log");
  const auto rows = Metrics(dir_ / "run");
  ASSERT_EQ(rows.size(), 40u);
  EXPECT_EQ(rows[0].at("alive_uavs_end"), "4");
  EXPECT_EQ(rows[1].at("alive_uavs_end"), "4");
  EXPECT_EQ(rows[2].at("alive_uavs_end"), "3");  // killed mid-episode; the episode went on
  EXPECT_EQ(rows[3].at("alive_uavs_end"), "3");
  EXPECT_EQ(rows[39].at("alive_uavs_end"), "4") << "the restarted actor serves again";
  EXPECT_NE(Slurp(dir_ / "envsim.log").find("actor 2 is back"), std::string::npos);
}

TEST_F(DistributedTest, AHungAnswerIsANodeFailureOfThatUavAlone) {
  // The process lives (its participant announces itself, its main thread
  // runs), but one answer hangs 2 s on the receive thread: after 200 ms the
  // actor stops asserting its UAV's liveliness, so envsim fails the UAV as
  // it would a dead actor's.  (What follows the hang is not tested here:
  // seen once in two runs, the actor's policy reader then got one version
  // every 6 s, and envsim asked for the actor's replacement as wedged.)
  const std::vector<std::string> sim = {"--set", "episode.slots=60", "--set", "failure.mode=none"};
  StartLearner(4, sim);  // 2 iterations of 2 environments
  StartEnvsim(sim);
  // Answer 80 of actor 1: iteration 1 (episodes 2 and 3), slot 20.
  for (int k = 0; k < 4; ++k) StartActor(k, k == 1 ? std::vector<std::string>{"--stall-after", "80"}
                                                   : std::vector<std::string>{});
  ASSERT_EQ(procs_.Wait("learner", 120), 0) << Slurp(dir_ / "learner.log");
  // Actor 1's liveliness lost once; nobody unheard.
  EXPECT_EQ(EnvsimFailures(), std::make_pair(std::string("1"), std::string("0")));
  EXPECT_NE(Slurp(dir_ / "envsim.log").find("actor 1 lost liveliness"), std::string::npos);
  for (int k = 0; k < 4; ++k) {
    const bool stuck = Slurp(dir_ / ("actor" + std::to_string(k) + ".log"))
                           .find("has been stuck for over") != std::string::npos;
    EXPECT_EQ(stuck, k == 1) << "actor " << k;  // the stalled one, and it alone
  }
  // Failed mid-episode in episodes 2 and 3; the episodes went on.
  EXPECT_EQ(MetricsColumn(dir_ / "run", "alive_uavs_end"),
            (std::vector<std::string>{"4", "4", "3", "3"}));
}

TEST_F(DistributedTest, StoppedActorIsAFailureExitsOnceContinuedAndARestartedOneServes) {
  // A hung actor process (SIGSTOP) stops asserting liveliness as a dead one
  // does.  Continued, it finds it was frozen past its participant's lease
  // (the others dropped it; Fast DDS does not mend a one-sided drop) and
  // exits with status 3 so that a fresh one (here the test's, under the
  // launcher its supervisor's) rejoins.
  const std::vector<std::string> sim = {"--set", "episode.slots=60", "--set", "failure.mode=none"};
  // Long enough for the restarted actor to serve again (about 25 ms an episode).
  constexpr int kEpisodes = 400;
  StartLearner(kEpisodes, sim);
  StartEnvsim(sim, {"--fault", "1:2:20"});
  for (int k = 0; k < 4; ++k) StartActor(k);
  ASSERT_TRUE(WaitFor(dir_ / "envsim.log", "FAULT kill-actor 1", 60)) << Slurp(dir_ / "envsim.log");
  const auto stopped = Clock::now();
  procs_.Signal("actor1", SIGSTOP);
  ASSERT_TRUE(WaitFor(dir_ / "envsim.log", "actor 1 lost liveliness", 10));
  const double detect_s = std::chrono::duration<double>(Clock::now() - stopped).count();
  EXPECT_LT(detect_s, 1.0);  // a hung actor is detected as a dead one is
  std::printf("failure detection after SIGSTOP: %.3f s\n", detect_s);
  ASSERT_TRUE(WaitFor(dir_ / "learner.log", "episode      6/" + std::to_string(kEpisodes), 60));
  // Frozen past the 1 s participant lease whatever the machine's speed.
  std::this_thread::sleep_until(stopped + std::chrono::milliseconds(1500));
  procs_.Signal("actor1", SIGCONT);
  ASSERT_EQ(procs_.Wait("actor1", 10), 3) << Slurp(dir_ / "actor1.log");
  EXPECT_NE(Slurp(dir_ / "actor1.log").find("this process was frozen for"), std::string::npos);
  EXPECT_EQ(Slurp(dir_ / "envsim.log").find("actor 1 is back"), std::string::npos);
  StartActor(1);
  ASSERT_EQ(procs_.Wait("learner", 180), 0) << Slurp(dir_ / "learner.log");
  const auto rows = Metrics(dir_ / "run");
  ASSERT_EQ(rows.size(), static_cast<size_t>(kEpisodes));
  EXPECT_EQ(rows[1].at("alive_uavs_end"), "4");
  EXPECT_EQ(rows[2].at("alive_uavs_end"), "3");
  EXPECT_EQ(rows.back().at("alive_uavs_end"), "4") << "the restarted actor serves again";
  EXPECT_NE(Slurp(dir_ / "envsim.log").find("actor 1 is back"), std::string::npos);
}

// The learner SIGKILLed mid-run (envsim and the actors go on) and started
// again: it resumes from its newest checkpoint, and the finished run is the
// uninterrupted one exactly - every episode, every update, the final weights
// byte for byte, as tag_learn train gives them in one go.
TEST_F(DistributedTest, KilledLearnerResumesAndTheRunEqualsAnUninterruptedOne) {
  StartTheTwinService(16);
  ASSERT_TRUE(WaitFor(dir_ / "learner.log", "episode      6/16", 60)) << Slurp(dir_ / "learner.log");
  procs_.Kill("learner", SIGKILL);
  StartLearnerOfTheTwin(16);
  ASSERT_EQ(procs_.Wait("learner", 120), 0) << Slurp(dir_ / "learner.log");
  const std::string log = Slurp(dir_ / "learner.log");
  std::smatch resumed;
  ASSERT_TRUE(std::regex_search(log, resumed, std::regex(R"(resumed at episode (\d+))"))) << log;
  std::printf("killed after episode 6; resumed at episode %s\n", resumed[1].str().c_str());
  EXPECT_GE(std::stoi(resumed[1]), 6);
  ExpectTheInProcessRunsTwin(16);  // rows never repeated, never going back
}

TEST_F(DistributedTest, AsynchronousModeKeepsThePolicyLagBounded) {
  // No failures: every agent is alive in every slot, so a stale slot leaves
  // exactly E x K = 8 samples out of the losses.
  const std::vector<std::string> sim = {"--set", "episode.slots=20", "--set", "failure.mode=none"};
  StartLearner(12, sim, {"--async", "--max-policy-lag", "1"});
  StartEnvsim(sim, {"--action-timeout", "30"});  // no late slot: every one left out is stale
  for (int k = 0; k < 4; ++k) StartActor(k);
  ASSERT_EQ(procs_.Wait("learner", 120), 0) << Slurp(dir_ / "learner.log");
  const auto rows = Metrics(dir_ / "run");
  ASSERT_EQ(rows.size(), 12u);
  // Iteration i (2 episodes) is collected while the learner makes version i,
  // so its actions come from weights <= i, never going back; slots acted
  // with weights more than one version behind are left out of learning and
  // counted as stale.
  // The learner orders iteration r + 1 before updating on rollout r, so
  // rollout r's actions come from weights r - 1 or newer; with the lag
  // bound L = 1 on top, no episode may have acted with weights older than
  // r - 2 (a policy stuck at version 0 fails here from iteration 3 on).
  long last = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    const long v = std::stol(rows[i].at("policy_version"));
    const long r = static_cast<long>(i / 2);
    EXPECT_LE(v, r) << "episode " << i;
    EXPECT_GE(v, r - 2) << "episode " << i;
    EXPECT_GE(v, last) << "episode " << i;
    last = v;
  }
  const std::string log = Slurp(dir_ / "learner.log");
  const auto at = log.find("stale slots");
  ASSERT_NE(at, std::string::npos);
  const long stale = std::stol(log.substr(log.rfind(", ", at) + 2));
  RecordProperty("stale_slots", std::to_string(stale));
  std::printf("asynchronous run: %ld stale slots dropped\n", stale);
  long left_out = 0;
  for (const auto& u : Csv(dir_ / "run" / "train.csv")) left_out += std::stol(u.at("late_samples"));
  EXPECT_EQ(left_out, stale * 8) << "the stale slots counted are the samples left out";
}

// The control of the test above: with no lag allowed (--max-policy-lag 0)
// the slots acted while the learner was still updating (older weights) are
// stale, so some are left out, exactly E x K = 8 samples each; a learner
// that ignored the bound or the stale filter would leave none out.
TEST_F(DistributedTest, AsynchronousModeWithNoLagAllowedLeavesTheOlderSlotsOut) {
  const std::vector<std::string> sim = {"--set", "episode.slots=20", "--set", "failure.mode=none"};
  const fs::path summary_path = dir_ / "learner.summary.json";
  StartLearner(12, sim, {"--async", "--max-policy-lag", "0", "--summary", summary_path.string()});
  StartEnvsim(sim, {"--action-timeout", "30"});
  for (int k = 0; k < 4; ++k) StartActor(k);
  ASSERT_EQ(procs_.Wait("learner", 120), 0) << Slurp(dir_ / "learner.log");
  std::ifstream in(summary_path);
  const nlohmann::json summary = nlohmann::json::parse(in);
  const long stale = summary.at("stale_slots").get<long>();
  std::printf("asynchronous run, no lag allowed: %ld stale slots of 120\n", stale);
  EXPECT_GT(stale, 0) << "no slot was stale with no lag allowed";
  long left_out = 0;
  for (const auto& u : Csv(dir_ / "run" / "train.csv")) left_out += std::stol(u.at("late_samples"));
  EXPECT_EQ(left_out, stale * 8);
}

// What a process said it dropped on `topic` when it stopped (the
// "dds drops on TOPIC: V of another schema version, P unparsable, C of bad
// content" line of dds::DdsContext::DropReport): {V, P, C}, or {-1} if absent.
std::vector<long> DropsOn(const std::string& log, const std::string& topic) {
  std::smatch m;
  const std::regex line("dds drops on " + topic +
                        R"(: (\d+) of another schema version, (\d+) unparsable, (\d+) of bad content)");
  if (!std::regex_search(log, m, line)) return {-1};
  return {std::stol(m[1]), std::stol(m[2]), std::stol(m[3])};
}

// The same counts from a process's summary.json ("drops": {topic:
// {"schema_version", "unparsable", "bad_content"}}), what tools read: {V, P,
// C}, or {-1} if the file or the topic is missing.
std::vector<long> SummaryDropsOn(const fs::path& summary_path, const std::string& topic) {
  std::ifstream in(summary_path);
  if (!in) return {-1};
  const nlohmann::json summary = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!summary.is_object() || !summary.contains("drops") || !summary["drops"].contains(topic))
    return {-1};
  const nlohmann::json& d = summary["drops"][topic];
  return {d.value("schema_version", -1L), d.value("unparsable", -1L), d.value("bad_content", -1L)};
}

// A hostile publisher on every topic the services read: on each, 2 messages
// of another schema version, 2 that do not parse, and well-formed messages
// each wrong in one way (an index, a size, a NaN).  Each process must drop
// them all and count them exactly, by topic and by reason, while training
// runs as if nothing were sent.
TEST_F(DistributedTest, HostileMessagesOnEveryTopicAreDroppedAndCountedExactly) {
  const std::vector<std::string> sim = {"--set", "episode.slots=20"};
  constexpr int E = 2, K = 4, kObsDim = 40, kStateDim = 133, kNeighbourDim = 11;  // K_U = 4
  tag::dds::DdsContext evil;
  ASSERT_TRUE(evil.Init(std::stoi(domain_), kProfile, "tag-test-hostile").ok());
  using tag::dds::QosKind;
  namespace topics = tag::topics;
  // Sends the two kinds every reader drops undecoded, then each message of
  // `bad`; paced so that reliable delivery brings each one.  A latched
  // writer keeps one sample per key, so there each message gets a key of
  // its own (key, key + 1, ...): none replaces another before delivery.
  auto attack = [&](tag::dds::EnvelopeWriter& w, uint32_t key,
                    const std::vector<std::pair<uint32_t, std::string>>& bad,
                    uint32_t key_step = 0) {
    const auto pause = std::chrono::milliseconds(30);
    for (uint32_t i = 0; i < 2; ++i) {
      EXPECT_TRUE(w.WriteRaw(key + 2 * i * key_step, tag::dds::kSchemaVersion + 1 + i, ""));
      std::this_thread::sleep_for(pause);
      EXPECT_TRUE(w.WriteRaw(key + (2 * i + 1) * key_step, tag::dds::kSchemaVersion,
                             std::string("\x0a\xff\x01", 3)));
      std::this_thread::sleep_for(pause);
    }
    for (const auto& [k, payload] : bad) {
      EXPECT_TRUE(w.WriteRaw(k, tag::dds::kSchemaVersion, payload));
      std::this_thread::sleep_for(pause);
    }
  };
  auto wait_matched = [](tag::dds::EnvelopeWriter& w, const std::string& who) {
    for (int i = 0; i < 600 && w.Matched() < 1; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ASSERT_GE(w.Matched(), 1) << who << " never matched the hostile writer";
  };
  auto bytes = [](const google::protobuf::MessageLite& m) { return m.SerializeAsString(); };

  // Each process also writes its drops to a summary.json, what tools read.
  auto summary_of = [&](const std::string& who) { return dir_ / (who + ".summary.json"); };
  auto summary_flag = [&](const std::string& who) {
    return std::vector<std::string>{"--summary", summary_of(who).string()};
  };
  // The learner, reading rollout steps (no envsim yet).
  StartLearner(16, sim, summary_flag("learner"));
  auto rollout = evil.Writer(topics::kRollout, QosKind::kStream);
  ASSERT_NE(rollout, nullptr);
  wait_matched(*rollout, "the learner");
  tag::msg::RolloutStep step;  // a well-formed first slot of envsim 0 ...
  step.set_num_envs(E);
  step.set_num_agents(K);
  step.set_obs_dim(kObsDim);
  step.set_state_dim(kStateDim);
  step.set_neighbour_dim(kNeighbourDim);
  for (int i = 0; i < E * K * kObsDim; ++i) step.add_obs(0.5f);
  for (int i = 0; i < E * kStateDim; ++i) step.add_global_state(0.5f);
  for (int i = 0; i < E * K * K * kNeighbourDim; ++i) step.add_neighbours(0.f);
  for (int i = 0; i < E * K * K; ++i) step.add_mask(1.f);
  for (int i = 0; i < E * K; ++i) {
    step.add_alive(true);
    step.add_actions(0);
    step.add_log_probs(-2.f);
  }
  for (int e = 0; e < E; ++e) step.add_rewards(1.f);
  // ... each copy wrong in one way (5 in all).
  auto unknown_envsim = step, wrong_key = step, wrong_shape = step, nan_reward = step,
       final_without_episodes = step;
  unknown_envsim.set_envsim_id(9);
  wrong_shape.set_num_envs(3);
  nan_reward.set_rewards(1, std::nanf(""));
  final_without_episodes.set_final(true);
  attack(*rollout, 0,
         {{9, bytes(unknown_envsim)}, {1, bytes(wrong_key)}, {0, bytes(wrong_shape)},
          {0, bytes(nan_reward)}, {0, bytes(final_without_episodes)}});

  // envsim, reading actions (no actor yet) and the learner's commands.
  StartEnvsim(sim, summary_flag("envsim"));
  auto actions = evil.Writer(topics::kActions, QosKind::kStream);
  auto control = evil.Writer(topics::kControl, QosKind::kLatched);
  ASSERT_NE(actions, nullptr);
  ASSERT_NE(control, nullptr);
  wait_matched(*actions, "envsim");
  wait_matched(*control, "envsim");
  tag::msg::Actions a;
  a.set_agent(0);
  for (int e = 0; e < E; ++e) {
    a.add_actions(0);
    a.add_log_probs(-2.f);
  }
  auto agent_nine = a, three_envs = a, action_out_of_range = a, nan_log_prob = a;  // 4
  agent_nine.set_agent(9);
  three_envs.add_actions(0);
  three_envs.add_log_probs(-2.f);
  action_out_of_range.set_actions(0, 99);
  nan_log_prob.set_log_probs(1, std::nanf(""));
  attack(*actions, 0,
         {{9, bytes(agent_nine)}, {0, bytes(three_envs)}, {0, bytes(action_out_of_range)},
          {0, bytes(nan_log_prob)}});
  tag::msg::Control sideways;  // 1: a command for a phase that does not exist
  sideways.set_iteration(1000);
  sideways.set_phase("sideways");
  sideways.set_learner_instance(12345);
  attack(*control, 100, {{104, bytes(sideways)}}, 1);

  // The actors, each reading its observations and the weights.
  for (int k = 0; k < K; ++k) StartActor(k, summary_flag("actor" + std::to_string(k)));
  std::vector<std::unique_ptr<tag::dds::EnvelopeWriter>> obs;
  for (int k = 0; k < K; ++k) {
    obs.push_back(evil.Writer(topics::ObservationTopic(k), QosKind::kStream));
    ASSERT_NE(obs.back(), nullptr);
  }
  for (int k = 0; k < K; ++k) {
    wait_matched(*obs[k], "actor " + std::to_string(k));
    tag::msg::Observations o;
    o.set_agent(k);
    o.set_num_envs(E);
    o.set_obs_dim(kObsDim);
    for (int i = 0; i < E * kObsDim; ++i) o.add_obs(0.5f);
    for (int e = 0; e < E; ++e) o.add_alive(true);
    o.set_min_policy_version(1000000);  // were one taken, it would wait, never answered
    auto other_key = o, other_agent = o, short_obs = o, nan_obs = o;  // 4
    other_agent.set_agent((k + 1) % K);
    short_obs.mutable_obs()->RemoveLast();
    nan_obs.set_obs(3, std::nanf(""));
    const uint32_t own = k, next = (k + 1) % K;
    attack(*obs[k], own,
           {{next, bytes(other_key)}, {own, bytes(other_agent)}, {own, bytes(short_obs)},
            {own, bytes(nan_obs)}});
  }
  // Weights: once every actor runs version 1, a blob that does not decode
  // (version 10^9) and valid weights older than version 1: both refused.
  for (int k = 0; k < K; ++k)
    ASSERT_TRUE(WaitFor(dir_ / ("actor" + std::to_string(k) + ".log"), "runs policy version 1", 60))
        << "actor " << k;
  auto policy = evil.Writer(topics::kPolicy, QosKind::kLatched);
  ASSERT_NE(policy, nullptr);
  wait_matched(*policy, "the actors");
  tag::PolicyWeights old_weights;
  old_weights.arch = tag::PolicyArch::Mlp(kObsDim, 11);
  old_weights.version = 0;
  for (const auto& [rows, cols] : old_weights.arch.LayerShapes()) {
    old_weights.weight.push_back(Eigen::MatrixXf::Zero(rows, cols));
    old_weights.bias.push_back(Eigen::VectorXf::Zero(rows));
  }
  tag::msg::Policy garbled, older;
  garbled.set_version(1000000000);
  garbled.set_blob("not a policy blob");
  older.set_version(0);
  older.set_blob(tag::EncodePolicyBlob(old_weights));
  attack(*policy, 200, {{204, bytes(garbled)}, {205, bytes(older)}}, 1);

  ASSERT_EQ(procs_.Wait("learner", 120), 0) << Slurp(dir_ / "learner.log");
  ASSERT_EQ(procs_.Wait("envsim", 15), 0) << Slurp(dir_ / "envsim.log");
  for (int k = 0; k < K; ++k) procs_.Kill("actor" + std::to_string(k), SIGTERM);  // waits
  // Training went on as if nothing were sent: every episode, one update per
  // iteration, none acted with the hostile weights.
  const auto rows = Metrics(dir_ / "run");
  ASSERT_EQ(rows.size(), 16u);
  for (size_t i = 0; i < rows.size(); ++i)
    EXPECT_EQ(rows[i].at("policy_version"), std::to_string(i / 2));
  // Each drop counted once, by topic and reason: {schema version, unparsable, content}.
  const std::string learner = Slurp(dir_ / "learner.log"), envsim = Slurp(dir_ / "envsim.log");
  EXPECT_EQ(DropsOn(learner, topics::kRollout), (std::vector<long>{2, 2, 5})) << learner;
  EXPECT_EQ(DropsOn(envsim, topics::kActions), (std::vector<long>{2, 2, 4})) << envsim;
  EXPECT_EQ(DropsOn(envsim, topics::kControl), (std::vector<long>{2, 2, 1})) << envsim;
  // And the same in each summary.json.
  EXPECT_EQ(SummaryDropsOn(summary_of("learner"), topics::kRollout), (std::vector<long>{2, 2, 5}));
  EXPECT_EQ(SummaryDropsOn(summary_of("envsim"), topics::kActions), (std::vector<long>{2, 2, 4}));
  EXPECT_EQ(SummaryDropsOn(summary_of("envsim"), topics::kControl), (std::vector<long>{2, 2, 1}));
  for (int k = 0; k < K; ++k) {
    const std::string actor = "actor" + std::to_string(k);
    const std::string log = Slurp(dir_ / (actor + ".log"));
    EXPECT_EQ(DropsOn(log, topics::ObservationTopic(k)), (std::vector<long>{2, 2, 4})) << log;
    EXPECT_EQ(DropsOn(log, topics::kPolicy), (std::vector<long>{2, 2, 0})) << log;
    EXPECT_EQ(SummaryDropsOn(summary_of(actor), topics::ObservationTopic(k)),
              (std::vector<long>{2, 2, 4}));
    EXPECT_EQ(SummaryDropsOn(summary_of(actor), topics::kPolicy), (std::vector<long>{2, 2, 0}));
    EXPECT_TRUE(log.find("policies adopted, 2 refused)") != std::string::npos) << log;
    EXPECT_TRUE(log.find("runs policy version 1000000000") == std::string::npos) << log;
  }
}

// The monitor, frozen past its lease, rejoins DDS as a new participant (its
// readers with it): what the old participant's readers dropped must stay in
// its counts.  A hostile writer's messages before the freeze (then the writer
// is gone: a latched writer would hand its history to the new participant)
// and another's after it; the summary adds both.
TEST_F(DistributedTest, MonitorKeepsItsDropsOverARejoin) {
  const fs::path summary_path = dir_ / "monitor.summary.json";
  procs_.Start("monitor",
               With({kBin + "/services/monitor/monitor", "--port", "0", "--summary",
                     summary_path.string()},
                    Dds()),
               dir_ / "monitor.log");
  tag::dds::DdsContext evil;
  ASSERT_TRUE(evil.Init(std::stoi(domain_), kProfile, "tag-test-hostile").ok());
  namespace topics = tag::topics;
  // `schema` messages of another schema version, then `garbled` that do not
  // parse, each on a key of its own (a latched writer keeps one per key).
  auto attack = [&](uint32_t first_key, int schema, int garbled) {
    auto w = evil.Writer(topics::kProgress, tag::dds::QosKind::kLatched);
    ASSERT_NE(w, nullptr);
    for (int i = 0; i < 600 && w->Matched() < 1; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ASSERT_GE(w->Matched(), 1) << "the monitor never matched the hostile writer";
    uint32_t key = first_key;
    for (int i = 0; i < schema; ++i)
      EXPECT_TRUE(w->WriteRaw(key++, tag::dds::kSchemaVersion + 1, ""));
    for (int i = 0; i < garbled; ++i)
      EXPECT_TRUE(w->WriteRaw(key++, tag::dds::kSchemaVersion, std::string("\x0a\xff\x01", 3)));
    std::this_thread::sleep_for(std::chrono::seconds(1));  // reliable delivery, then the writer goes
  };
  attack(0, 2, 2);
  procs_.Signal("monitor", SIGSTOP);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // past the lease (1 s)
  procs_.Signal("monitor", SIGCONT);
  ASSERT_TRUE(WaitFor(dir_ / "monitor.log", "rejoined DDS as a new participant (rejoin 1)", 30))
      << Slurp(dir_ / "monitor.log");
  attack(10, 1, 3);
  procs_.Kill("monitor", SIGTERM);  // waits
  std::ifstream in(summary_path);
  ASSERT_TRUE(in) << Slurp(dir_ / "monitor.log");
  const nlohmann::json summary = nlohmann::json::parse(in);
  EXPECT_GE(summary.at("dds_rejoins").get<int>(), 1);
  EXPECT_EQ(SummaryDropsOn(summary_path, topics::kProgress), (std::vector<long>{3, 5, 0}))
      << Slurp(dir_ / "monitor.log");
  // The log's line says the same.
  EXPECT_EQ(DropsOn(Slurp(dir_ / "monitor.log"), topics::kProgress), (std::vector<long>{3, 5, 0}));
}

TEST_F(DistributedTest, SecurityTrainsAndKeepsStrangersAndWrongRolesOut) {
  const fs::path sec = dir_ / "security";
  ASSERT_EQ(std::system(("bash " + std::string(TAG_SOURCE_DIR) +
                         "/deploy/security/make_security.sh " + sec.string() + " >/dev/null")
                            .c_str()),
            0);
  for (const char* role : {"learner", "envsim", "actor"})
    profiles_[role] = (sec / ("profile_" + std::string(role) + ".xml")).string();
  const std::vector<std::string> sim = {"--set", "episode.slots=40"};
  StartLearner(12, sim);
  StartEnvsim(sim);
  for (int k = 0; k < 4; ++k) StartActor(k);
  const std::string probe = kBin + "/tests/dds_probe";
  // In the same 8 s: a participant without an identity of this CA, and (the
  // positive control) one with an actor's identity, both listening for the
  // weights and agent 0's observations.
  procs_.Start("stranger", {probe, "--profile", kProfile, "--domain", domain_, "--listen", "8"},
               dir_ / "stranger.log");
  procs_.Start("member",
               {probe, "--profile", profiles_["actor"], "--domain", domain_, "--listen", "8"},
               dir_ / "member.log");
  // An actor's identity trying to publish (valid, newer) weights.
  procs_.Start("impostor",
               {probe, "--profile", profiles_["actor"], "--domain", domain_, "--publish-policy", "4"},
               dir_ / "impostor.log");
  ASSERT_EQ(procs_.Wait("stranger", 30), 0);
  ASSERT_EQ(procs_.Wait("member", 30), 0);
  ASSERT_EQ(procs_.Wait("impostor", 30), 0);
  ASSERT_EQ(procs_.Wait("learner", 120), 0) << Slurp(dir_ / "learner.log");
  EXPECT_EQ(Metrics(dir_ / "run").size(), 12u);
  // Every actor served the whole run under its grants: none lost its
  // liveliness or went unheard (an actor refused a writer exits at start).
  EXPECT_EQ(EnvsimFailures(), std::make_pair(std::string("0"), std::string("0")));
  // The probes' own result lines (Fast DDS logs its security errors around them).
  auto result = [&](const std::string& name) {
    std::stringstream ss(Slurp(dir_ / (name + ".log")));
    std::vector<std::string> lines;
    for (std::string l; std::getline(ss, l);)
      if (l.rfind("probe: ", 0) == 0) lines.push_back(l);
    return lines;
  };
  const std::vector<std::string> member = result("member");
  ASSERT_EQ(member.size(), 1u);
  ASSERT_NE(member[0], "probe: received 0 samples") << "the positive control received nothing";
  EXPECT_EQ(result("stranger"), std::vector<std::string>{"probe: received 0 samples"});
  // Refused at creation by the access control, not merely unmatched.
  EXPECT_EQ(result("impostor"), std::vector<std::string>{"probe: policy writer refused"});
  EXPECT_NE(Slurp(dir_ / "impostor.log").find("tag/v1/learner/policy topic not found in allow rule"),
            std::string::npos);
  for (int k = 0; k < 4; ++k)
    EXPECT_EQ(Slurp(dir_ / ("actor" + std::to_string(k) + ".log")).find("version 1000000000"),
              std::string::npos) << "actor " << k << " adopted the impostor's weights";
}

}  // namespace
