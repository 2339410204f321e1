// How an agent chooses its action from its policy's output: the one rule the
// in-process trainer, the actor processes and `envsim run --policy` share,
// so that a run is the same numbers whichever of them flies it.
//
//   greedy:  the most probable action (evaluation; for QMIX the argmax Q);
//   sample:  drawn from the policy (MAPPO's training);
//   epsilon: uniform with probability epsilon, else greedy (QMIX's training;
//            no log-probability).
// The randomness is ChoiceRandom(run_seed, episode, slot, agent)
// (common/seeds.h): the choice depends on those indices alone, not on
// batching, process or timing.
#ifndef COMMON_ACTION_CHOICE_H_
#define COMMON_ACTION_CHOICE_H_

#include <cstdint>

#include "common/agent_interface.h"
#include "common/policy.h"

namespace tag {

enum class ChoiceMode { kGreedy, kSample, kEpsilonGreedy };

// Which choice a run makes: greedy evaluation, else epsilon-greedy when
// epsilon > 0 (QMIX), else sampling (MAPPO).
inline ChoiceMode ChoiceModeFor(bool greedy, double epsilon) {
  if (greedy) return ChoiceMode::kGreedy;
  return epsilon > 0 ? ChoiceMode::kEpsilonGreedy : ChoiceMode::kSample;
}

// Who chooses, and when: the indices of the choice's randomness.
struct ChoiceKey {
  uint64_t run_seed = 0;
  uint64_t episode = 0;
  uint32_t slot = 0;
  uint32_t agent = 0;
};

struct ActionChoice {
  int action = kHoverAction;
  float log_prob = 0.0f;  // of the chosen action; 0 for epsilon-greedy
};


// One alive agent's choice from its observation's log-probabilities (a row
// of ActorPolicy::LogProbsBatch).
ActionChoice ChooseAction(const ActorPolicy& policy, const float* log_probs, ChoiceMode mode,
                          double epsilon, const ChoiceKey& key);

}  // namespace tag

#endif  // COMMON_ACTION_CHOICE_H_
