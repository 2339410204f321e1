#include "common/action_choice.h"

namespace tag {

ActionChoice ChooseAction(const ActorPolicy& policy, const float* log_probs, ChoiceMode mode,
                          double epsilon, const ChoiceKey& key) {
  ActionChoice c;
  switch (mode) {
    case ChoiceMode::kGreedy:
      c.action = policy.GreedyFrom(log_probs);
      c.log_prob = log_probs[c.action];
      break;
    case ChoiceMode::kSample: {
      ChoiceRandom rng(key.run_seed, key.episode, key.slot, key.agent);
      c.action = policy.SampleFrom(log_probs, rng);
      c.log_prob = log_probs[c.action];
      break;
    }
    case ChoiceMode::kEpsilonGreedy: {
      ChoiceRandom rng(key.run_seed, key.episode, key.slot, key.agent);
      c.action = policy.EpsilonGreedyFrom(log_probs, epsilon, rng);  // log-probabilities unused
      break;
    }
  }
  return c;
}

}  // namespace tag
