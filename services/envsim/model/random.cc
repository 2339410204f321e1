#include "services/envsim/model/random.h"

#include "services/envsim/model/channel_kernel.h"

namespace tag::envsim {

const double* NormalSampler::Draw(Rng& rng, int n) {
  const int words = 2 * ((n + 1) / 2);
  bits_.resize(words);
  normals_.resize(words);
  for (int i = 0; i < words; ++i) bits_[i] = rng();
  kernel::BoxMuller(bits_.data(), n, normals_.data());
  return normals_.data();
}

}  // namespace tag::envsim
