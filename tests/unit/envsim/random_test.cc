// The simulator's engine must give std::mt19937_64's words exactly: the
// random streams of every run, and so every result, depend on it.
#include "services/envsim/model/random.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace tag::envsim {
namespace {

constexpr int kWords = 2000;  // six regenerations of the 312-word state

TEST(Mt19937_64Test, TheTenThousandthWordIsTheStandards) {
  // [rand.predef]: the 10000th consecutive invocation of a default-constructed
  // mt19937_64 produces 9981545732273789042.
  Mt19937_64 rng;
  uint64_t word = 0;
  for (int i = 0; i < 10000; ++i) word = rng();
  EXPECT_EQ(word, 9981545732273789042ULL);
}

TEST(Mt19937_64Test, IntegerSeedsGiveTheWordsOfStdMt19937_64) {
  for (uint64_t seed : {0ULL, 1ULL, 5489ULL, 0x8000000000000007ULL, ~0ULL}) {
    std::mt19937_64 reference(seed);
    Mt19937_64 rng(seed);
    for (int i = 0; i < kWords; ++i) ASSERT_EQ(rng(), reference()) << "seed " << seed << " word " << i;
  }
}

TEST(Mt19937_64Test, SeedSequencesGiveTheWordsOfStdMt19937_64) {
  for (uint32_t seed : {0u, 1u, 42u, 4000000000u}) {
    for (uint32_t stream : {0u, 1u, 3u}) {
      std::seed_seq for_reference{seed, 0u, stream}, for_rng{seed, 0u, stream};
      std::mt19937_64 reference(for_reference);
      Mt19937_64 rng(for_rng);
      for (int i = 0; i < kWords; ++i)
        ASSERT_EQ(rng(), reference()) << "seed " << seed << " stream " << stream << " word " << i;
    }
  }
}

TEST(Mt19937_64Test, FillGivesTheWordsOfOneCallEach) {
  // Chunks that end before, at and across the regeneration boundary, mixed
  // with single calls.
  std::mt19937_64 reference(7);
  Mt19937_64 rng(7);
  std::vector<uint64_t> words;
  int drawn = 0;
  for (int chunk : {1, 7, 0, 304, 312, 313, 1000, 2, 311, 624}) {
    words.assign(chunk, 0);
    rng.Fill(words.data(), chunk);
    for (int i = 0; i < chunk; ++i) ASSERT_EQ(words[i], reference()) << "word " << drawn + i;
    drawn += chunk;
    ASSERT_EQ(rng(), reference()) << "the single word after " << drawn;
    ++drawn;
  }
}

TEST(Mt19937_64Test, StdDistributionsDrawTheSameValues) {
  // What the models draw through <random> is unchanged by the engine.
  std::seed_seq for_reference{3u, 0u, 1u}, for_rng{3u, 0u, 1u};
  std::mt19937_64 reference(for_reference);
  Mt19937_64 rng(for_rng);
  std::normal_distribution<double> normal_a, normal_b;
  std::uniform_real_distribution<double> unit_a, unit_b;
  std::uniform_int_distribution<int> pick_a(0, 6), pick_b(0, 6);
  for (int i = 0; i < 500; ++i) {
    ASSERT_EQ(normal_a(rng), normal_b(reference));
    ASSERT_EQ(unit_a(rng), unit_b(reference));
    ASSERT_EQ(pick_a(rng), pick_b(reference));
  }
}

}  // namespace
}  // namespace tag::envsim
