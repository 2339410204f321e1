// Random streams.  Every stochastic model takes its engine explicitly; an
// environment derives one independent stream per purpose from its seed, so
// adding draws to one model never shifts another's (ns-3's AssignStreams idea).
#ifndef SERVICES_ENVSIM_MODEL_RANDOM_H_
#define SERVICES_ENVSIM_MODEL_RANDOM_H_

#include <cstdint>
#include <random>

namespace tag::envsim {

using Rng = std::mt19937_64;

enum class RandomStream : uint32_t { kInit = 0, kUsers = 1, kUavNoise = 2, kFailures = 3 };

inline Rng MakeStream(uint64_t seed, RandomStream stream) {
  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32),
                    static_cast<uint32_t>(stream)};
  return Rng(seq);
}

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_MODEL_RANDOM_H_
