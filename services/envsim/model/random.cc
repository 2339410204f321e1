#include "services/envsim/model/random.h"

#include <algorithm>

#include "services/envsim/model/channel_kernel.h"
#include "services/envsim/model/vector_clones.h"

namespace tag::envsim {

namespace {
constexpr int kShift = 156;  // m: the recurrence's middle word
constexpr uint64_t kTwist = 0xb5026f5aa96619e9ULL;
constexpr uint64_t kUpper = ~uint64_t{0} << 31;  // the top w - r = 33 bits
constexpr uint64_t kLower = ~kUpper;

inline uint64_t Twist(uint64_t high_of, uint64_t low_of, uint64_t mid) {
  const uint64_t y = (high_of & kUpper) | (low_of & kLower);
  return mid ^ (y >> 1) ^ (kTwist & (0 - (y & 1)));  // branchless (y & 1) ? a : 0
}

// The two loops live in free functions: clang refuses to clone a member
// function that the header's inline operator() has already used.
TAG_VECTOR_CLONES
void RegenerateState(uint64_t* x) {
  // libstdc++'s _M_gen_rand, in the same three parts; each loop's lanes are
  // independent (word k reads k + 1 before it is written, and k + 156 or
  // k - 156, all outside the lanes written together).
  constexpr int n = Mt19937_64::kStateWords;
  for (int k = 0; k < n - kShift; ++k) x[k] = Twist(x[k], x[k + 1], x[k + kShift]);
  for (int k = n - kShift; k < n - 1; ++k) x[k] = Twist(x[k], x[k + 1], x[k + kShift - n]);
  x[n - 1] = Twist(x[n - 1], x[0], x[kShift - 1]);
}

TAG_VECTOR_CLONES
void TemperWords(const uint64_t* from, int n, uint64_t* out) {
  for (int i = 0; i < n; ++i) out[i] = Mt19937_64::Temper(from[i]);
}

}  // namespace

void Mt19937_64::Seed(result_type seed) {
  // [rand.eng.mers]: x_i = f (x_{i-1} xor (x_{i-1} >> (w - 2))) + i.
  state_[0] = seed;
  for (int i = 1; i < kStateWords; ++i)
    state_[i] = 6364136223846793005ULL * (state_[i - 1] ^ (state_[i - 1] >> 62)) + i;
  next_ = kStateWords;
}

void Mt19937_64::Seed(std::seed_seq& seq) {
  // [rand.eng.mers]: k = 2 32-bit words per state word, low word first; a
  // state that is zero (x_0 in its top 33 bits, every other word in all)
  // becomes x_0 = 2^63.
  uint32_t words[2 * kStateWords];
  seq.generate(words, words + 2 * kStateWords);
  bool zero = true;
  for (int i = 0; i < kStateWords; ++i) {
    state_[i] = uint64_t{words[2 * i]} | (uint64_t{words[2 * i + 1]} << 32);
    zero = zero && (i == 0 ? (state_[0] & kUpper) == 0 : state_[i] == 0);
  }
  if (zero) state_[0] = uint64_t{1} << 63;
  next_ = kStateWords;
}

void Mt19937_64::Regenerate() {
  RegenerateState(state_);
  next_ = 0;
}

void Mt19937_64::Fill(result_type* out, int n) {
  while (n > 0) {
    if (next_ == kStateWords) Regenerate();
    const int take = std::min(n, kStateWords - next_);
    TemperWords(state_ + next_, take, out);
    next_ += take;
    out += take;
    n -= take;
  }
}

const double* NormalSampler::Draw(Rng& rng, int n) {
  const int words = 2 * ((n + 1) / 2);
  bits_.resize(words);
  normals_.resize(words);
  rng.Fill(bits_.data(), words);
  kernel::BoxMuller(bits_.data(), n, normals_.data());
  return normals_.data();
}

}  // namespace tag::envsim
