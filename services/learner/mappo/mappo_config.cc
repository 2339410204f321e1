#include "services/learner/mappo/mappo_config.h"

namespace tag::learn {

const EnumNames<ActorArch>& ActorArchNames() {
  static const EnumNames<ActorArch> names{{ActorArch::kMlp, "mlp"},
                                          {ActorArch::kAttention, "attention"}};
  return names;
}
const EnumNames<CriticArch>& CriticArchNames() {
  static const EnumNames<CriticArch> names{{CriticArch::kTag, "tag"}, {CriticArch::kMlp, "mlp"}};
  return names;
}
const EnumNames<CriticNeighbours>& CriticNeighboursNames() {
  static const EnumNames<CriticNeighbours> names{{CriticNeighbours::kAll, "all"},
                                                 {CriticNeighbours::kInRange, "in_range"}};
  return names;
}
const EnumNames<CriticPool>& CriticPoolNames() {
  static const EnumNames<CriticPool> names{{CriticPool::kAttention, "attention"},
                                           {CriticPool::kMean, "mean"}};
  return names;
}
const EnumNames<CriticState>& CriticStateNames() {
  static const EnumNames<CriticState> names{{CriticState::kGlobal, "global"},
                                            {CriticState::kAgentSpecific, "agent_specific"}};
  return names;
}
const EnumNames<UpdateEngine>& UpdateEngineNames() {
  static const EnumNames<UpdateEngine> names{{UpdateEngine::kEigen, "eigen"},
                                             {UpdateEngine::kLibTorch, "libtorch"}};
  return names;
}

namespace {
template <typename E>
std::string NameIn(const EnumNames<E>& names, E v) {
  for (const auto& [value, name] : names)
    if (value == v) return name;
  return "?";
}
}  // namespace

std::string Name(ActorArch v) { return NameIn(ActorArchNames(), v); }
std::string Name(CriticArch v) { return NameIn(CriticArchNames(), v); }
std::string Name(CriticNeighbours v) { return NameIn(CriticNeighboursNames(), v); }
std::string Name(CriticPool v) { return NameIn(CriticPoolNames(), v); }
std::string Name(CriticState v) { return NameIn(CriticStateNames(), v); }
std::string Name(UpdateEngine v) { return NameIn(UpdateEngineNames(), v); }

ConfigSchema PpoConfigSchema(PpoConfig& c) {
  ConfigSchema s;
  s.AddDouble("actor_lr", &c.actor_lr, 0, 1, "actor Adam learning rate");
  s.AddDouble("critic_lr", &c.critic_lr, 0, 1, "critic Adam learning rate");
  s.AddBool("anneal_lr", &c.anneal_lr, "anneal both learning rates linearly to 0");
  s.AddInt("epochs", &c.epochs, 1, 1000, "PPO epochs per update");
  s.AddInt("minibatch", &c.minibatch, 1, 1 << 20, "agent-slots per minibatch");
  s.AddDouble("clip", &c.clip, 0, 1, "PPO clip epsilon");
  s.AddDouble("entropy_start", &c.entropy_start, 0, 10, "entropy coefficient at the start");
  s.AddDouble("entropy_end", &c.entropy_end, 0, 10, "entropy coefficient at the end");
  s.AddDouble("huber_delta", &c.huber_delta, 1e-6, 1e6, "Huber loss threshold delta");
  s.AddDouble("gamma", &c.gamma, 0, 1, "discount factor");
  s.AddDouble("gae_lambda", &c.gae_lambda, 0, 1, "GAE lambda");
  s.AddDouble("max_grad_norm", &c.max_grad_norm, 1e-6, 1e6, "gradient-norm clip");
  s.AddBool("value_norm", &c.value_norm, "normalise value targets by running statistics");
  s.AddBool("ros", &c.ros,
            "Random Observation Shuffling of the TA-GAT critic's neighbour slots (it is "
            "permutation-invariant, so this changes nothing but the draw)");
  s.AddBool("ros_actor", &c.ros_actor,
            "ROS of the present neighbour slots of the actor's observations in PPO minibatches");
  s.AddEnum("actor", &c.actor, ActorArchNames(),
            "mlp: the shared MLP; attention: masked attention pools the neighbour slots");
  s.AddBool("ego_skip", &c.ego_skip, "TA-GAT fusion keeps the ego skip W_self h_k");
  s.AddEnum("critic_neighbours", &c.critic_neighbours, CriticNeighboursNames(),
            "TA-GAT attends to every active node, or to those within R_comm");
  s.AddEnum("critic_pool", &c.critic_pool, CriticPoolNames(),
            "TA-GAT pools the neighbour embeddings by attention, or by their mean (no W_Q, W_K)");
  s.AddEnum("critic_state", &c.critic_state, CriticStateNames(),
            "MLP critic input: every agent in index order, or the agent's own first and the "
            "others relative to it");
  s.AddBool("critic_input_norm", &c.critic_input_norm,
            "MLP critic: normalise its inputs by running per-feature mean and std");
  s.AddInt("actor_hidden", &c.actor_hidden, 4, 4096, "actor hidden width");
  s.AddInt("critic_hidden", &c.critic_hidden, 4, 4096, "critic hidden width (both critics)");
  s.AddEnum("engine", &c.engine, UpdateEngineNames(),
            "eigen: hand-written forward/backward of both actors and both critics (same "
            "maths, other float order); libtorch: autograd");
  s.AddInt("update_threads", &c.update_threads, 1, 2,
           "eigen engine: threads of the update (2: actor and critic at once; same results)");
  return s;
}

std::string CriticVariant(const PpoConfig& cfg) {
  const bool tag = cfg.critic == CriticArch::kTag;
  std::string v = Name(cfg.critic);
  if (tag && cfg.critic_pool != CriticPool::kAttention) v += " pool=" + Name(cfg.critic_pool);
  if (!tag && cfg.critic_state != CriticState::kGlobal) v += " state=" + Name(cfg.critic_state);
  if (!tag && cfg.critic_input_norm) v += " input_norm";
  return v;
}

std::string PpoConfigYaml(const PpoConfig& cfg) {
  PpoConfig copy = cfg;  // the schema binds to a mutable struct
  std::string yaml = PpoConfigSchema(copy).ToYamlSection("ppo");
  // The critic follows the method; it is recorded, not settable.
  return yaml.insert(yaml.find('\n') + 1, "  critic: " + Name(cfg.critic) + "  # from the method\n");
}

}  // namespace tag::learn
