// Random streams.  Every stochastic model takes its engine explicitly; an
// environment derives one independent stream per purpose from its seed, so
// adding draws to one model never shifts another's (ns-3's AssignStreams idea).
#ifndef SERVICES_ENVSIM_MODEL_RANDOM_H_
#define SERVICES_ENVSIM_MODEL_RANDOM_H_

#include <cstdint>
#include <random>
#include <vector>

namespace tag::envsim {

using Rng = std::mt19937_64;

enum class RandomStream : uint32_t { kInit = 0, kUsers = 1, kUavNoise = 2, kFailures = 3 };

inline Rng MakeStream(uint64_t seed, RandomStream stream) {
  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32),
                    static_cast<uint32_t>(stream)};
  return Rng(seq);
}

// Standard normal draws in batches: Box-Muller over the engine's 64-bit
// words, vectorised (std::normal_distribution draws one at a time and was a
// third of a slot's cost).  Same engine state, same draws.
class NormalSampler {
 public:
  // n draws of N(0, 1); the pointer stays valid until the next call.
  const double* Draw(Rng& rng, int n);

 private:
  std::vector<unsigned long long> bits_;
  std::vector<double> normals_;
};

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_MODEL_RANDOM_H_
