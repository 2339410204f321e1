#include "services/learner/trainer.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>

#include "common/policy.h"
#include "services/envsim/vector_env.h"
#include "services/learner/mappo.h"

namespace tag::learn {

namespace fs = std::filesystem;
using envsim::CriticGraphLayout;
using envsim::EpisodeAccumulator;
using envsim::EpisodeRow;
using envsim::EpisodeSeed;
using envsim::RunFolder;
using envsim::StepResult;
using envsim::UavNetworkEnv;

namespace {

// Newest checkpoint file in `dir` by the episode count in its name.
std::vector<fs::path> CheckpointsNewestFirst(const fs::path& dir) {
  std::vector<std::pair<long long, fs::path>> found;
  const std::regex name("ckpt-([0-9]+)\\.pt");
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::smatch m;
    const std::string f = e.path().filename().string();
    if (std::regex_match(f, m, name)) found.emplace_back(std::stoll(m[1]), e.path());
  }
  std::sort(found.rbegin(), found.rend());
  std::vector<fs::path> out;
  for (auto& [n, p] : found) out.push_back(p);
  return out;
}

}  // namespace

struct Trainer::Impl {
  envsim::SimConfig sim;
  TrainerOptions opt;
  PpoConfig ppo;
};

Trainer::Trainer(const envsim::SimConfig& sim, const TrainerOptions& opt, const PpoConfig& ppo)
    : impl_(new Impl{sim, opt, ppo}) {}
Trainer::~Trainer() = default;

Status Trainer::Run(const std::function<void(const TrainReport&)>& on_update) {
  const envsim::SimConfig& sim = impl_->sim;
  const TrainerOptions& opt = impl_->opt;
  PpoConfig ppo = impl_->ppo;
  if (opt.method == "tag-mappo") {
    ppo.critic = "tag";
  } else if (opt.method == "mlp-mappo") {
    ppo.critic = "mlp";
  } else {
    return Status::Error("unknown method '" + opt.method + "' (expected tag-mappo or mlp-mappo)");
  }
  if (opt.num_envs < 1) return Status::Error("num_envs must be at least 1");
  ppo.total_episodes = opt.episodes;
  UseOneThread();

  const int E = opt.num_envs;
  envsim::VectorEnv venv(sim, E, opt.seed);
  const envsim::EnvSpec spec = venv.spec();
  const int K = spec.num_agents, T = spec.episode_slots, obs_dim = spec.obs_dim;
  const int ego_dim = CriticGraphLayout::EgoDim(K), slots = CriticGraphLayout::Slots(K);
  const int nd = CriticGraphLayout::kNeighbourDim;
  const int flat_dim = K * obs_dim + spec.state_dim + K;
  const MlpArch arch = MlpArch::Actor(obs_dim, spec.num_actions, ppo.actor_hidden);
  MappoLearner learner(ppo, arch, ego_dim, slots, nd, flat_dim, opt.seed);

  // Resume from the newest readable checkpoint.
  const fs::path ckpt_dir = fs::path(opt.run_dir) / "checkpoints";
  int64_t episodes_done = 0, update = 0;
  double wall_offset = 0;
  bool resumed = false;
  for (const fs::path& p : CheckpointsNewestFirst(ckpt_dir)) {
    try {
      const auto j = nlohmann::json::parse(learner.Load(p.string(), "trainer"));
      episodes_done = j.at("episodes_done");
      update = j.at("update");
      wall_offset = j.at("wall_time_s");
      resumed = true;
      break;
    } catch (const std::exception& e) {
      // A damaged checkpoint (never ours: they are renamed into place) is skipped.
      fs::rename(p, p.string() + ".bad");
    }
  }
  StatusOr<RunFolder> folder = RunFolder::Open(opt.run_dir, /*append=*/resumed);
  if (!folder.ok()) return folder.status();
  if (resumed) {
    Status s = folder->TruncateEpisodesFrom(episodes_done);
    if (!s.ok()) return s;
  } else {
    PpoConfig ppo_copy = ppo;
    std::string yaml = envsim::SimConfigToYaml(sim) + "# learner\nppo:\n";
    std::istringstream lines(PpoConfigSchema(ppo_copy).ToYaml());
    for (std::string l; std::getline(lines, l);) yaml += "  " + l + "\n";
    yaml += "trainer:\n  method: " + opt.method + "\n  episodes: " +
            std::to_string(opt.episodes) + "\n  num_envs: " + std::to_string(E) +
            "\n  seed: " + std::to_string(opt.seed) + "\n";
    Status s = folder->WriteConfig(yaml);
    if (!s.ok()) return s;
  }
  const fs::path train_csv = fs::path(opt.run_dir) / "train.csv";
  const bool train_header = !resumed || !fs::exists(train_csv);
  std::ofstream train(train_csv, resumed ? std::ios::app : std::ios::trunc);
  if (train_header)
    train << "update,episodes_done,policy_version,policy_loss,value_loss,entropy,approx_kl,"
             "clip_fraction,entropy_coef,actor_lr,samples,env_steps_per_s,wall_time_s\n";

  Rollout r;
  r.obs_dim = obs_dim;
  if (ppo.critic == "tag") {
    r.ego_dim = ego_dim;
    r.slots = slots;
    r.neighbour_dim = nd;
  } else {
    r.flat_dim = flat_dim;
  }
  MlpPolicy policy(learner.ExportPolicy());
  std::vector<int> actions(E * K);
  std::vector<StepResult> results;
  std::vector<float> state(spec.state_dim);
  const auto start = std::chrono::steady_clock::now();
  auto wall = [&] {
    return wall_offset +
           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };

  auto record_critic_row = [&](int t) {
    for (int e = 0; e < E; ++e) {
      const UavNetworkEnv& env = venv.env(e);
      for (int k = 0; k < K; ++k) {
        const size_t i = (static_cast<size_t>(t) * E + e) * K + k;
        r.alive[i] = env.UavAlive(k) ? 1 : 0;
        if (ppo.critic == "tag") {
          env.CriticGraph(k, &r.ego[i * ego_dim], &r.neighbours[i * slots * nd],
                          &r.mask[i * slots]);
        } else {
          // [all observations | global state | one-hot k]: the shared part once per env.
          float* f = &r.flat[i * flat_dim];
          if (k == 0) {
            env.Observations(f);
            env.GlobalState(f + K * obs_dim);
          } else {
            std::copy_n(f - flat_dim, K * obs_dim + spec.state_dim, f);
          }
          std::fill(f + K * obs_dim + spec.state_dim, f + flat_dim, 0.0f);
          f[K * obs_dim + spec.state_dim + k] = 1.0f;
        }
      }
    }
  };

  int updates_this_run = 0;
  while (episodes_done < opt.episodes) {
    if (opt.stop_after_updates >= 0 && updates_this_run >= opt.stop_after_updates) break;
    const auto t0 = std::chrono::steady_clock::now();
    const envsim::MobilityPhase phase = envsim::PhaseForEpisode(episodes_done, sim.phase);
    for (int e = 0; e < E; ++e) venv.env(e).Reset(EpisodeSeed(opt.seed, episodes_done + e), phase);
    r.Resize(T, E, K);
    std::vector<EpisodeAccumulator> acc(E);
    const uint64_t behaviour_version = learner.policy_version();

    for (int t = 0; t < T; ++t) {
      record_critic_row(t);
      for (int e = 0; e < E; ++e) {
        const UavNetworkEnv& env = venv.env(e);
        for (int k = 0; k < K; ++k) {
          const size_t i = (static_cast<size_t>(t) * E + e) * K + k;
          float* o = &r.obs[i * obs_dim];
          env.Observation(k, o);
          int a = envsim::kHoverAction;
          float lp = 0.0f;
          if (r.alive[i]) a = policy.Sample(o, learner.rng(), &lp);
          r.actions[i] = a;
          r.log_probs[i] = lp;
          actions[e * K + k] = a;
        }
      }
      venv.Step(actions, results);
      for (int e = 0; e < E; ++e) {
        r.rewards[t * E + e] = static_cast<float>(results[e].metrics.reward);
        acc[e].Add(results[e]);
      }
    }
    record_critic_row(T);  // the bootstrap state

    const auto t1 = std::chrono::steady_clock::now();
    const double progress = static_cast<double>(episodes_done) / opt.episodes;
    const UpdateStats st = learner.Update(r, progress);
    policy = MlpPolicy(learner.ExportPolicy());
    ++update;
    ++updates_this_run;

    TrainReport rep;
    for (int e = 0; e < E; ++e) {
      EpisodeRow row = acc[e].Finish();
      row.episode = episodes_done + e;
      row.method = opt.method;
      row.scenario = sim.scenario;
      row.phase = envsim::PhaseName(phase);
      row.seed = opt.seed;
      row.policy_version = static_cast<int64_t>(behaviour_version);
      row.wall_time_s = wall();
      Status s = folder->AppendEpisode(row);
      if (!s.ok()) return s;
      rep.reward += row.reward / E;
      rep.coverage += row.coverage / E;
    }
    episodes_done += E;
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rep.episodes_done = episodes_done;
    rep.episodes_total = opt.episodes;
    rep.update = update;
    rep.policy_version = learner.policy_version();
    rep.policy_loss = st.policy_loss;
    rep.value_loss = st.value_loss;
    rep.entropy = st.entropy;
    rep.env_steps_per_s = static_cast<double>(T) * E * K / dt;
    rep.seconds_per_episode = dt / E;
    rep.rollout_s = std::chrono::duration<double>(t1 - t0).count();
    rep.update_s = dt - rep.rollout_s;
    rep.wall_time_s = wall();
    rep.resumed = resumed && updates_this_run == 1;
    train << update << ',' << episodes_done << ',' << rep.policy_version << ','
          << st.policy_loss << ',' << st.value_loss << ',' << st.entropy << ',' << st.approx_kl
          << ',' << st.clip_fraction << ',' << st.entropy_coef << ',' << st.actor_lr << ','
          << st.samples << ',' << rep.env_steps_per_s << ',' << rep.wall_time_s << '\n'
          << std::flush;

    const bool last = episodes_done >= opt.episodes;
    if (last || update % opt.checkpoint_every == 0) {
      nlohmann::json j = {{"episodes_done", episodes_done},
                          {"update", update},
                          {"wall_time_s", wall()},
                          {"method", opt.method}};
      const fs::path p = ckpt_dir / ("ckpt-" + std::to_string(episodes_done) + ".pt");
      learner.Save(p.string(), "trainer", j.dump());
      const auto all = CheckpointsNewestFirst(ckpt_dir);
      for (size_t i = 3; i < all.size(); ++i) fs::remove(all[i]);  // keep the newest three
    }
    if (on_update) on_update(rep);
  }
  return Status::Ok();
}

}  // namespace tag::learn
