#include "services/learner/qmix/qmix_config.h"

namespace tag::learn {

ConfigSchema QmixConfigSchema(QmixConfig& c) {
  ConfigSchema s;
  s.AddInt("agent_hidden", &c.agent_hidden, 4, 4096, "agent Q-network hidden width");
  s.AddInt("mixer_embed", &c.mixer_embed, 1, 4096, "mixing-network width");
  s.AddInt("hypernet_hidden", &c.hypernet_hidden, 1, 4096, "hypernetwork hidden width");
  s.AddDouble("lr", &c.lr, 0, 1, "Adam learning rate");
  s.AddDouble("gamma", &c.gamma, 0, 1, "discount factor");
  s.AddDouble("max_grad_norm", &c.max_grad_norm, 1e-6, 1e6, "gradient-norm clip");
  s.AddInt("batch_size", &c.batch_size, 1, 1 << 20, "transitions per gradient step");
  s.AddInt("gradient_steps", &c.gradient_steps, 0, 1 << 20, "gradient steps per iteration");
  s.AddInt("replay_episodes", &c.replay_episodes, 1, 100000, "replay capacity in episodes");
  s.AddInt("warmup_episodes", &c.warmup_episodes, 0, 100000, "episodes before learning starts");
  s.AddDouble("epsilon_start", &c.epsilon_start, 0, 1, "exploration epsilon at the start");
  s.AddDouble("epsilon_end", &c.epsilon_end, 0, 1, "exploration epsilon after annealing");
  s.AddDouble("epsilon_anneal_share", &c.epsilon_anneal_share, 0, 1,
              "share of the episodes over which epsilon anneals");
  s.AddDouble("target_tau", &c.target_tau, 0, 1, "Polyak step of the target networks");
  s.AddBool("double_q", &c.double_q, "double Q-learning targets");
  return s;
}

std::string QmixConfigYaml(const QmixConfig& cfg) {
  QmixConfig copy = cfg;  // the schema binds to a mutable struct
  return QmixConfigSchema(copy).ToYamlSection("qmix");
}

}  // namespace tag::learn
