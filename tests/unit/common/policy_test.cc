#include "common/policy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace tag {
namespace {

PolicyWeights RandomWeights(const PolicyArch& arch, uint64_t version) {
  PolicyWeights w;
  w.arch = arch;
  w.version = version;
  std::srand(7);
  for (size_t l = 0; l + 1 < arch.dims.size(); ++l) {
    w.weight.push_back(Eigen::MatrixXf::Random(arch.dims[l + 1], arch.dims[l]));
    w.bias.push_back(Eigen::VectorXf::Random(arch.dims[l + 1]));
  }
  return w;
}

PolicyWeights RandomLayers(const PolicyArch& arch) {
  PolicyWeights w;
  w.arch = arch;
  std::srand(11);
  for (auto [rows, cols] : arch.LayerShapes()) {
    w.weight.push_back(Eigen::MatrixXf::Random(rows, cols));
    w.bias.push_back(Eigen::VectorXf::Random(rows));
  }
  return w;
}

// An observation of a fleet of `fleet` with `present` neighbours (the spec's
// layout: self 4, GBS 3, K_U - 1 slots of 7, user cues 12), features drawn.
std::vector<float> Observation(int fleet, int present) {
  std::vector<float> obs(19 + 7 * (fleet - 1), 0.0f);
  std::srand(3);
  for (int i = 0; i < 7; ++i) obs[i] = std::rand() / float(RAND_MAX) - 0.5f;
  for (int s = 0; s < present; ++s) {
    for (int i = 0; i < 6; ++i) obs[7 + 7 * s + i] = std::rand() / float(RAND_MAX) - 0.5f;
    obs[7 + 7 * s + 6] = 1.0f;
  }
  for (int i = 0; i < 12; ++i) obs[obs.size() - 12 + i] = std::rand() / float(RAND_MAX);
  return obs;
}

TEST(PolicyBlobTest, AnAttentionPolicyFliesAnotherFleetSize) {
  const PolicyWeights trained = RandomLayers(PolicyArch::Attention(40, 11));  // K_U = 4
  const std::string blob = EncodePolicyBlob(trained);
  StatusOr<PolicyWeights> at8 = DecodePolicyBlobAnyFleet(blob, PolicyArch::Attention(68, 11));
  ASSERT_TRUE(at8.ok()) << at8.status().message();
  EXPECT_EQ(at8->arch, PolicyArch::Attention(68, 11));
  EXPECT_FALSE(DecodePolicyBlob(blob, PolicyArch::Attention(68, 11)).ok());  // the strict decoder
  // Absent slots take no part in the attention: 3 neighbours seen by a fleet
  // of 8 (4 empty slots) give the fleet of 4's probabilities.
  ActorPolicy p4(trained), p8(*at8);
  std::vector<float> o4 = Observation(4, 3), o8(68, 0.0f);
  std::copy(o4.begin(), o4.begin() + 28, o8.begin());     // self, GBS, 3 slots
  std::copy(o4.end() - 12, o4.end(), o8.end() - 12);      // the user cues
  std::vector<float> lp4(11), lp8(11);
  p4.LogProbs(o4.data(), lp4.data());
  p8.LogProbs(o8.data(), lp8.data());
  for (int a = 0; a < 11; ++a) EXPECT_FLOAT_EQ(lp8[a], lp4[a]) << a;
  // Its own size decodes as before.
  EXPECT_TRUE(DecodePolicyBlobAnyFleet(blob, PolicyArch::Attention(40, 11)).ok());
}

TEST(PolicyBlobTest, AnMlpPolicyAtAnotherFleetSizeIsRefusedSaying) {
  const std::string blob = EncodePolicyBlob(RandomWeights(PolicyArch::Mlp(40, 11), 1));
  StatusOr<PolicyWeights> w = DecodePolicyBlobAnyFleet(blob, PolicyArch::Mlp(68, 11));
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.status().message(),
            "policy blob: an mlp policy trained on a fleet of 4 UAVs (mlp-tanh:40-64-64-11) cannot fly "
            "a fleet of 8: its first layer is as wide as its fleet's observation; only the attention "
            "actor flies another fleet size");
  // An mlp blob where an attention policy is expected: refused.
  EXPECT_FALSE(DecodePolicyBlobAnyFleet(blob, PolicyArch::Attention(68, 11)).ok());
}

TEST(PolicyBlobTest, RoundTripIsBitForBit) {
  const PolicyArch arch = PolicyArch::Mlp(40, 11);
  const PolicyWeights w = RandomWeights(arch, 42);
  const std::string blob = EncodePolicyBlob(w);
  StatusOr<PolicyWeights> back = DecodePolicyBlob(blob, arch);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->version, 42u);
  for (size_t l = 0; l < w.weight.size(); ++l) {
    EXPECT_EQ(0, std::memcmp(w.weight[l].data(), back->weight[l].data(),
                             w.weight[l].size() * sizeof(float)));
    EXPECT_TRUE(w.bias[l] == back->bias[l]);
  }
  EXPECT_EQ(EncodePolicyBlob(*back), blob);
}

TEST(PolicyBlobTest, RefusesAnotherArchitecture) {
  const std::string blob = EncodePolicyBlob(RandomWeights(PolicyArch::Mlp(40, 11), 1));
  StatusOr<PolicyWeights> r = DecodePolicyBlob(blob, PolicyArch::Mlp(47, 11));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("architecture"), std::string::npos);
}

TEST(PolicyBlobTest, RefusesTruncatedAndCorruptedBlobs) {
  const PolicyArch arch = PolicyArch::Mlp(40, 11);
  const std::string blob = EncodePolicyBlob(RandomWeights(arch, 1));
  for (size_t n : {size_t(0), size_t(3), size_t(20), blob.size() / 2, blob.size() - 1})
    EXPECT_FALSE(DecodePolicyBlob(blob.substr(0, n), arch).ok()) << n;
  std::string flipped = blob;
  flipped[blob.size() / 2] ^= 0x10;
  StatusOr<PolicyWeights> r = DecodePolicyBlob(flipped, arch);
  EXPECT_FALSE(r.ok());
  std::string magic = blob;
  magic[0] = 'X';
  EXPECT_FALSE(DecodePolicyBlob(magic, arch).ok());
}

TEST(PolicyBlobTest, RefusesNanAndInf) {
  const PolicyArch arch = PolicyArch::Mlp(40, 11);
  PolicyWeights w = RandomWeights(arch, 1);
  w.weight[1](3, 4) = std::numeric_limits<float>::quiet_NaN();
  StatusOr<PolicyWeights> r = DecodePolicyBlob(EncodePolicyBlob(w), arch);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("NaN"), std::string::npos);
  w = RandomWeights(arch, 1);
  w.bias[2][0] = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(DecodePolicyBlob(EncodePolicyBlob(w), arch).ok());
}

TEST(ActorPolicyTest, SamplesFollowTheDistribution) {
  const PolicyArch arch = PolicyArch::Mlp(5, 3, 8);
  ActorPolicy p(RandomWeights(arch, 1));
  const float obs[5] = {0.1f, -0.2f, 0.3f, 0.0f, 1.0f};
  float lp[3];
  p.LogProbs(obs, lp);
  EXPECT_NEAR(std::exp(lp[0]) + std::exp(lp[1]) + std::exp(lp[2]), 1.0, 1e-5);
  std::mt19937_64 rng(3);
  int count[3] = {0, 0, 0};
  const int n = 30000;
  for (int i = 0; i < n; ++i) {
    float l;
    const int a = p.Sample(obs, rng, &l);
    EXPECT_FLOAT_EQ(l, lp[a]);
    ++count[a];
  }
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(count[a] / double(n), std::exp(lp[a]), 0.015);
  float g;
  const int greedy = p.Greedy(obs, &g);
  for (int a = 0; a < 3; ++a) EXPECT_GE(lp[greedy], lp[a]);
}

TEST(ActorPolicyTest, BatchMatchesOneByOneAndDrawsTheSameActions) {
  const PolicyArch arch = PolicyArch::Mlp(40, 11);
  ActorPolicy p(RandomWeights(arch, 1));
  const int n = 16;
  std::vector<float> obs(n * 40);
  std::mt19937 gen(5);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  for (float& x : obs) x = u(gen);
  std::vector<float> batch(n * 11);
  p.LogProbsBatch(obs.data(), n, batch.data());
  std::mt19937_64 rng_one(9), rng_batch(9);
  int same = 0;
  for (int e = 0; e < n; ++e) {
    float one[11];
    p.LogProbs(&obs[e * 40], one);
    for (int a = 0; a < 11; ++a) EXPECT_NEAR(batch[e * 11 + a], one[a], 1e-4) << e << " " << a;
    float lp;
    same += p.Sample(&obs[e * 40], rng_one, &lp) == p.SampleFrom(&batch[e * 11], rng_batch);
    float g;
    EXPECT_EQ(p.Greedy(&obs[e * 40], &g), p.GreedyFrom(&batch[e * 11])) << e;
    EXPECT_EQ(p.EpsilonGreedy(&obs[e * 40], 0.5, rng_one),
              p.EpsilonGreedyFrom(&batch[e * 11], 0.5, rng_batch)) << e;
  }
  EXPECT_EQ(same, n);  // same draws: the rng streams stay in step
}

}  // namespace
}  // namespace tag
