// Fuzzes what the services do with a message off the wire, past protobuf:
// the first byte picks the message kind, the rest is its payload.  Each
// message that parses goes through the receiver's own check (common/
// wire_checks.h incl. CheckRolloutStep, DecodePolicyBlob, ParsePhase), and
// whatever passes is then used as the receiver uses it (the policy's forward
// pass, the monitor's JSON, the rollout record), with the sizes the check
// promises asserted: a check that lets a bad message through is a crash here,
// not a corrupted run.  Seeds: real messages captured from a run
// (corpus/wire/captured_*, dds_probe --capture).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string_view>
#include <vector>

#include "common/phases.h"
#include "common/policy.h"
#include "common/rollout/rollout_codec.h"
#include "common/wire_checks.h"
#include "messages.pb.h"
#include "services/envsim/env/network_env.h"
#include "services/monitor/fleet_json.h"

namespace {

// The run the receivers are configured for: K_U = 4 (obs_dim 40, state_dim
// 133), 11 actions, 2 environments per envsim (as the captured seeds).
constexpr int kEnvs = 2, kAgents = 4, kObsDim = 40, kStateDim = 133, kActions = 11;

void Require(bool ok) {
  if (!ok) __builtin_trap();
}

const tag::ActorPolicy& ZeroPolicy() {
  static const tag::ActorPolicy policy = [] {
    tag::PolicyWeights w;
    w.arch = tag::PolicyArch::Mlp(kObsDim, kActions);
    for (const auto& [rows, cols] : w.arch.LayerShapes()) {
      w.weight.push_back(Eigen::MatrixXf::Zero(rows, cols));
      w.bias.push_back(Eigen::VectorXf::Zero(rows));
    }
    return tag::ActorPolicy(std::move(w));
  }();
  return policy;
}

void Rollout(const uint8_t* p, int n) {
  tag::msg::RolloutStep step;
  if (!step.ParseFromArray(p, n)) return;
  if (!tag::wire::CheckRolloutStep(step, kEnvs, kAgents, kObsDim, kStateDim,
                                   tag::rollout::CriticGraphLayout::kNeighbourDim)
           .ok())
    return;
  tag::rollout::StepRecord rec;
  tag::rollout::FillStep(step, &rec);
  const size_t agents = static_cast<size_t>(kEnvs) * kAgents;
  Require(rec.obs.size() == agents * kObsDim && rec.global_state.size() == kEnvs * size_t(kStateDim));
  Require(rec.alive.size() == agents && rec.acted.size() == agents);
  Require(rec.actions.size() == agents && rec.log_probs.size() == agents &&
          rec.rewards.size() == size_t(kEnvs));
  for (int a : rec.actions) Require(a >= 0 && a < kActions);
  for (float v : rec.obs) Require(std::isfinite(v));
  for (float v : rec.rewards) Require(std::isfinite(v));
  for (const auto& m : step.episodes()) (void)tag::rollout::DecodeEpisode(m);
}

void Observations(const uint8_t* p, int n) {
  tag::msg::Observations o;
  if (!o.ParseFromArray(p, n)) return;
  // The actor of the agent the message names, on that agent's key: the check
  // of everything else is what is explored.
  if (!tag::wire::CheckObservations(o, o.agent(), static_cast<int>(o.agent()), kObsDim).ok())
    return;
  const int envs = static_cast<int>(o.num_envs());
  Require(envs >= 1 && o.obs_size() == envs * kObsDim && o.alive_size() == envs);
  std::vector<float> log_probs(static_cast<size_t>(envs) * kActions);
  ZeroPolicy().LogProbsBatch(o.obs().data(), envs, log_probs.data());
  for (float v : log_probs) Require(std::isfinite(v));
}

void Actions(const uint8_t* p, int n) {
  tag::msg::Actions a;
  if (!a.ParseFromArray(p, n)) return;
  if (!tag::wire::CheckActions(a, a.agent(), kEnvs, kAgents, kActions).ok()) return;
  Require(a.agent() < static_cast<uint32_t>(kAgents) && a.actions_size() == kEnvs &&
          a.log_probs_size() == kEnvs);
  for (int e = 0; e < kEnvs; ++e)
    Require(a.actions(e) >= 0 && a.actions(e) < kActions && std::isfinite(a.log_probs(e)));
}

void Policy(const uint8_t* p, int n) {
  tag::msg::Policy pol;
  if (!pol.ParseFromArray(p, n)) return;
  auto w = tag::DecodePolicyBlob(pol.blob(), tag::PolicyArch::Mlp(kObsDim, kActions));
  if (!w.ok()) return;
  const tag::ActorPolicy policy(std::move(*w));
  std::vector<float> obs(kObsDim, 0.5f), log_probs(kActions);
  policy.LogProbs(obs.data(), log_probs.data());
}

void Control(const uint8_t* p, int n) {
  tag::msg::Control c;
  if (!c.ParseFromArray(p, n)) return;
  auto phase = tag::ParsePhase(c.phase());
  if (phase.ok()) Require(c.phase() == tag::PhaseName(*phase));
}

void Fleet(const uint8_t* p, int n) {
  tag::msg::FleetFrame f;
  if (!f.ParseFromArray(p, n)) return;
  if (!tag::wire::CheckFleetFrame(f).ok()) return;
  const int users = f.user_x_m_size();
  Require(f.nodes_size() >= 1 && f.user_y_m_size() == users && f.user_node_size() == users &&
          f.actors_size() == f.nodes_size() - 1);
  for (int32_t node : f.user_node()) Require(node >= -1 && node < f.nodes_size());
  // What the monitor publishes must be JSON its page can read.
  for (const std::string& text : {tag::monitor::FleetJson(f), tag::monitor::UsersJson(f),
                                  tag::monitor::MetricsJson(f), tag::monitor::HealthJson(f)})
    Require(nlohmann::json::accept(text));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t* p = data + 1;
  const int n = static_cast<int>(size - 1);
  switch (data[0] % 6) {
    case 0: Rollout(p, n); break;
    case 1: Observations(p, n); break;
    case 2: Actions(p, n); break;
    case 3: Policy(p, n); break;
    case 4: Control(p, n); break;
    default: Fleet(p, n); break;
  }
  return 0;
}
