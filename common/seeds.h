// Every seed of a run, derived from the run seed alone.  These are the rules
// that make a run reproducible whatever runs it (the in-process trainer,
// `envsim run`, the DDS service with any number of envsims, actors and
// environments per envsim):
//  - episode n of a run is simulated from EpisodeSeed(run_seed, n), whichever
//    process and environment slot runs it;
//  - a built-in controller's own randomness in episode n (random actions,
//    K-Means's first centroids) comes from ControllerSeed(run_seed, n);
//  - agent k's choice of action in slot t of episode n draws from
//    ChoiceRandom(run_seed, n, t, k) (common/action_choice.h).
#ifndef COMMON_SEEDS_H_
#define COMMON_SEEDS_H_

#include <cstdint>

namespace tag {

// Mixes the run seed with an episode index (splitmix64 finaliser).
uint64_t EpisodeSeed(uint64_t run_seed, uint64_t episode);
// The seed of a controller's own randomness in an episode.
inline uint64_t ControllerSeed(uint64_t run_seed, uint64_t episode) {
  return EpisodeSeed(run_seed, episode) ^ 0xC0FFEEULL;
}

// The randomness of one agent's choice in one slot of one episode
// (SplitMix64, Steele et al. 2014, as a uniform random bit generator),
// derived from the run seed and those indices alone.
class ChoiceRandom {
 public:
  using result_type = uint64_t;
  ChoiceRandom(uint64_t run_seed, uint64_t episode, uint32_t slot, uint32_t agent);
  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return ~result_type{0}; }
  result_type operator()();

 private:
  uint64_t state_;
};

}  // namespace tag

#endif  // COMMON_SEEDS_H_
