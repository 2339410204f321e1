// Random streams.  Every stochastic model takes its engine explicitly; an
// environment derives one independent stream per purpose from its seed, so
// adding draws to one model never shifts another's (ns-3's AssignStreams idea).
#ifndef SERVICES_ENVSIM_MODEL_RANDOM_H_
#define SERVICES_ENVSIM_MODEL_RANDOM_H_

#include <cstdint>
#include <limits>
#include <random>
#include <vector>

namespace tag::envsim {

// MT19937-64 with the output of std::mt19937_64, word for word, for the same
// seed (an integer or a seed sequence, as [rand.eng.mers] defines them), and
// a bulk Fill.  libstdc++ regenerates the 312-word state and tempers each
// word one at a time; here both loops are vectorised (the state's recurrence
// reads words 1 and 156 ahead, so eight lanes are independent), which took
// the generator from a seventh of a slot's cost to almost nothing.  The
// equality with std::mt19937_64 is tested (random_test.cc).
class Mt19937_64 {
 public:
  using result_type = uint64_t;
  static constexpr int kStateWords = 312;
  static constexpr result_type kDefaultSeed = 5489u;

  Mt19937_64() { Seed(kDefaultSeed); }
  explicit Mt19937_64(result_type seed) { Seed(seed); }
  explicit Mt19937_64(std::seed_seq& seq) { Seed(seq); }

  void Seed(result_type seed);
  void Seed(std::seed_seq& seq);

  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return std::numeric_limits<result_type>::max(); }

  result_type operator()() {
    if (next_ == kStateWords) Regenerate();
    return Temper(state_[next_++]);
  }
  // The next n outputs, as n calls of operator() would give them.
  void Fill(result_type* out, int n);

  static result_type Temper(result_type z) {
    z ^= (z >> 29) & 0x5555555555555555ULL;
    z ^= (z << 17) & 0x71d67fffeda60000ULL;
    z ^= (z << 37) & 0xfff7eee000000000ULL;
    return z ^ (z >> 43);
  }

 private:
  void Regenerate();

  result_type state_[kStateWords];
  int next_ = kStateWords;  // index of the next word to temper
};

using Rng = Mt19937_64;

enum class RandomStream : uint32_t { kInit = 0, kUsers = 1, kUavNoise = 2, kFailures = 3, kFleet = 4 };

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
  std::vector<uint64_t> bits_;
  std::vector<double> normals_;
};

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_MODEL_RANDOM_H_
