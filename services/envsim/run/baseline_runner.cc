#include "services/envsim/run/baseline_runner.h"

#include <algorithm>
#include <chrono>

#include "services/envsim/env/vector_env.h"

namespace tag::envsim {

Status RunBaseline(const SimConfig& cfg, const BaselineRunOptions& opt, RunFolder& run,
                   const SlotCallback& on_slot, const EpisodeCallback& on_episode) {
  StatusOr<std::unique_ptr<Controller>> controller =
      opt.controller == "policy"
          ? (opt.policy ? StatusOr<std::unique_ptr<Controller>>(std::make_unique<PolicyController>(
                              *opt.policy, opt.method.empty() ? "policy" : opt.method,
                              opt.sample))
                        : Status::Error("controller 'policy' needs policy weights"))
          : MakeController(opt.controller);
  if (!controller.ok()) return controller.status();
  const std::string method = opt.method.empty() ? opt.controller : opt.method;
  std::optional<MobilityPhase> fixed_phase;
  if (opt.phase != "schedule") {
    StatusOr<MobilityPhase> p = ParsePhase(opt.phase);
    if (!p.ok()) return p.status();
    fixed_phase = *p;
  }
  const auto start = std::chrono::steady_clock::now();
  UavNetworkEnv env(cfg);
  std::vector<int> actions;
  std::vector<uint8_t> alive_in_slot;
  for (int64_t ep = 0; ep < opt.episodes; ++ep) {
    const MobilityPhase phase = fixed_phase ? *fixed_phase : PhaseForEpisode(ep, cfg.phase);
    env.Reset(EpisodeSeed(opt.seed, ep), phase);  // common/seeds.h: the rules of every run
    (*controller)->Reset(env, opt.seed, ep);
    EpisodeAccumulator acc;
    while (!env.IsDone()) {
      (*controller)->Act(env, actions);
      alive_in_slot.clear();
      for (const UavState& u : env.uavs()) alive_in_slot.push_back(u.alive ? 1 : 0);
      const StepResult r = env.Step(actions);
      acc.Add(r);
      if (opt.write_trace) {
        Status s = run.AppendTrace(ep, method, cfg.scenario, opt.seed, r, env, alive_in_slot);
        if (!s.ok()) return s;
      }
      if (std::find(opt.user_slots.begin(), opt.user_slots.end(), r.slot) != opt.user_slots.end())
        if (Status s = run.AppendUsers(ep, r.slot, env); !s.ok()) return s;
      if (on_slot) on_slot(ep, r, env);
    }
    rollout::EpisodeRow row = acc.Finish();
    row.episode = ep;
    row.method = method;
    row.scenario = cfg.scenario;
    row.phase = PhaseName(phase);
    row.seed = opt.seed;
    row.policy_version = 0;
    row.wall_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    Status s = run.AppendEpisode(row);
    if (!s.ok()) return s;
    if (on_episode) on_episode(row);
  }
  return Status::Ok();
}

}  // namespace tag::envsim
