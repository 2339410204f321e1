#include "common/seeds.h"

namespace tag {

namespace {
uint64_t SplitMix64(uint64_t& state) {
  uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
}  // namespace

uint64_t EpisodeSeed(uint64_t run_seed, uint64_t episode) {
  uint64_t z = run_seed * 0x9E3779B97F4A7C15ULL + episode + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

ChoiceRandom::ChoiceRandom(uint64_t run_seed, uint64_t episode, uint32_t slot, uint32_t agent) {
  // Each index is folded in through a full SplitMix64 step, so neighbouring
  // (episode, slot, agent) triples start far apart.
  uint64_t s = run_seed;
  s = SplitMix64(s) ^ episode;
  s = SplitMix64(s) ^ ((static_cast<uint64_t>(slot) << 32) | agent);
  state_ = SplitMix64(s);
}

ChoiceRandom::result_type ChoiceRandom::operator()() { return SplitMix64(state_); }

}  // namespace tag
