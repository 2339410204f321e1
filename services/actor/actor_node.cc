#include "services/actor/actor_node.h"

#include <spdlog/spdlog.h>

#include <random>

#include "common/dds/topics.h"
#include "messages.pb.h"
#include "services/envsim/network_env.h"
#include "services/envsim/vector_env.h"

namespace tag::actor {

Status ActorNode::Configure(const ActorOptions& opt) {
  opt_ = opt;
  if (opt.agent < 0 || opt.agent >= opt.num_agents)
    return Status::Error("agent " + std::to_string(opt.agent) + " is outside [0, " +
                         std::to_string(opt.num_agents) + ")");
  arch_ = MlpArch::Actor(envsim::ObservationLayout::Size(opt.num_agents), envsim::kNumActions);
  Status s = dds_.Init(opt.domain, opt.profile_file, "tag-actor-" + std::to_string(opt.agent),
                       opt.liveliness_lease_s);
  if (!s.ok()) return s;
  obs_reader_ = dds_.Reader(topics::ObservationTopic(opt.agent), dds::QosKind::kStream);
  policy_reader_ = dds_.Reader(topics::kPolicy, dds::QosKind::kLatched);
  action_writer_ = dds_.Writer(topics::kActions, dds::QosKind::kLiveStream);
  if (!obs_reader_ || !policy_reader_ || !action_writer_)
    return Status::Error("cannot create the actor's DDS readers and writers");
  return Status::Ok();
}

void ActorNode::Stop() { stop_ = true; }  // async-signal-safe: Run polls it every 20 ms

void ActorNode::HandlePolicy(const dds::Sample& s) {
  msg::Policy p;
  if (!policy_reader_->Decode(s, &p)) return;
  StatusOr<PolicyWeights> w = DecodePolicyBlob(p.blob(), arch_);
  if (!w.ok()) {
    ++counters_.policies_refused;
    spdlog::warn("actor {}: refused policy version {}: {} (keeping version {})", opt_.agent,
                 p.version(), w.status().message(), policy_version());
    return;
  }
  if (!policy_.empty() && w->version <= policy_.version()) {
    if (w->version < policy_.version()) {
      ++counters_.policies_refused;
      spdlog::warn("actor {}: refused policy version {}: older than version {} it runs",
                   opt_.agent, w->version, policy_.version());
    }
    return;
  }
  policy_ = MlpPolicy(std::move(*w));
  // QMIX weights come with an exploration epsilon; NaN or out of [0, 1]: none.
  const double eps = p.exploration_epsilon();
  epsilon_ = (eps > 0.0 && eps <= 1.0) ? eps : 0.0;
  ++counters_.policies_adopted;
  spdlog::info("actor {}: runs policy version {}{}", opt_.agent, policy_.version(),
               epsilon_ > 0 ? fmt::format(" (epsilon-greedy, epsilon {:.3f})", epsilon_) : "");
}

void ActorNode::Answer(const msg::Observations& obs) {
  const int e_count = static_cast<int>(obs.num_envs());
  msg::Actions out;
  out.set_envsim_id(obs.envsim_id());
  out.set_iteration(obs.iteration());
  out.set_slot(obs.slot());
  out.set_agent(opt_.agent);
  out.set_policy_version(policy_.version());
  // Seeded by (seed, agent, iteration, slot): a synchronous run draws the same
  // actions whatever the timing.
  std::mt19937_64 rng(envsim::EpisodeSeed(opt_.seed * 1000003ULL + opt_.agent * 7919ULL +
                                              obs.envsim_id(),
                                          obs.iteration() * 1000003ULL + obs.slot()));
  for (int e = 0; e < e_count; ++e) {
    int a = envsim::kHoverAction;
    float lp = 0.0f;
    if (obs.alive(e)) {
      const float* o = obs.obs().data() + static_cast<size_t>(e) * obs.obs_dim();
      if (obs.greedy())
        a = policy_.Greedy(o, &lp);
      else if (epsilon_ > 0)
        a = policy_.EpsilonGreedy(o, epsilon_, rng);  // QMIX: log-probabilities unused
      else
        a = policy_.Sample(o, rng, &lp);
    }
    out.add_actions(a);
    out.add_log_probs(lp);
  }
  action_writer_->Write(opt_.agent, out);
  ++counters_.answered;
}

void ActorNode::Run() {
  spdlog::info("actor {}: serving", opt_.agent);
  auto next_assert = std::chrono::steady_clock::now();
  while (!stop_) {
    if (std::chrono::steady_clock::now() >= next_assert) {
      action_writer_->AssertLiveliness();  // the heartbeat of this UAV's control process
      next_assert = std::chrono::steady_clock::now() + std::chrono::milliseconds(100);
    }
    while (auto s = policy_reader_->Take(std::chrono::milliseconds(0))) HandlePolicy(*s);
    // Observations held back for newer weights may be answerable now.
    for (auto it = pending_.begin(); it != pending_.end();) {
      msg::Observations o;
      o.ParseFromString(it->second);
      if (!policy_.empty() && policy_.version() >= o.min_policy_version()) {
        Answer(o);
        it = pending_.erase(it);
      } else {
        ++it;
      }
    }
    auto s = obs_reader_->Take(std::chrono::milliseconds(20));
    if (!s) continue;
    if (s->key != static_cast<uint32_t>(opt_.agent)) continue;  // another agent's
    msg::Observations o;
    if (!obs_reader_->Decode(*s, &o)) continue;
    const size_t e_count = o.num_envs();
    if (o.agent() != static_cast<uint32_t>(opt_.agent) ||
        o.obs_dim() != static_cast<uint32_t>(arch_.dims.front()) ||
        o.obs_size() != static_cast<int>(e_count * o.obs_dim()) ||
        o.alive_size() != static_cast<int>(e_count) || e_count == 0 || e_count > 4096) {
      ++counters_.bad_observations;
      obs_reader_->DropBadContent("observation of wrong agent or sizes");
      continue;
    }
    if (policy_.empty() || policy_.version() < o.min_policy_version()) {
      pending_[o.envsim_id()] = s->payload;  // answer once the weights arrive
      continue;
    }
    Answer(o);
  }
}

}  // namespace tag::actor
