// The learner's settings presets (deploy/configs/learner/presets.yaml,
// compiled into the training flags): tuned by default, Table II one flag away.
#include <gtest/gtest.h>

#include "services/learner/tools/training_flags.h"

namespace tag::learn {
namespace {

TrainingSettings Read(TrainingFlags f) {
  StatusOr<TrainingSettings> s = ReadTrainingFlags(f);
  EXPECT_TRUE(s.ok()) << s.status().message();
  return s.ok() ? *s : TrainingSettings{};
}

// The tuned settings of docs/results/tune-2026-12-17 (the K_U = 4 search).
TEST(PresetsTest, TheDefaultIsTheTunedLearner) {
  for (const char* method : {"tag-mappo", "mlp-mappo"}) {
    TrainingFlags f;
    f.method = method;
    const PpoConfig p = Read(f).ppo;
    EXPECT_EQ(p.actor_lr, 0.000680983) << method;
    EXPECT_EQ(p.critic_lr, 0.000903398);
    EXPECT_EQ(p.entropy_start, 0.0335077);
    EXPECT_EQ(p.entropy_end, 0.00918792);
    EXPECT_EQ(p.epochs, 8);
    EXPECT_EQ(p.minibatch, 712);
    EXPECT_EQ(p.gae_lambda, 0.82372);
    EXPECT_EQ(p.huber_delta, 3.2617);
    EXPECT_EQ(p.clip, 0.2);  // what the search did not touch stays Table II's
  }
}

// Table II of the paper: actor 1e-4, critic 5e-4, entropy 0.1 -> 0.01,
// 10 epochs, minibatch 256, GAE 0.95, Huber 2.
TEST(PresetsTest, Table2IsThePapersSettings) {
  TrainingFlags f;
  f.preset = "table2";
  const PpoConfig p = Read(f).ppo;
  EXPECT_EQ(p.actor_lr, 1e-4);
  EXPECT_EQ(p.critic_lr, 5e-4);
  EXPECT_EQ(p.entropy_start, 0.1);
  EXPECT_EQ(p.epochs, 10);
  EXPECT_EQ(p.minibatch, 256);
  EXPECT_EQ(p.gae_lambda, 0.95);
  EXPECT_EQ(p.huber_delta, 2.0);
}

TEST(PresetsTest, AFlagOverridesThePresetAndQmixKeepsItsDefaults) {
  TrainingFlags f;
  f.ppo_overrides = {"epochs=3"};
  EXPECT_EQ(Read(f).ppo.epochs, 3);
  EXPECT_EQ(Read(f).ppo.minibatch, 712);
  TrainingFlags q;
  q.method = "qmix";
  EXPECT_EQ(Read(q).qmix.lr, QmixConfig{}.lr);  // its search kept the defaults
}

TEST(PresetsTest, AnUnknownPresetIsRefusedNamingTheKnownOnes) {
  TrainingFlags f;
  f.preset = "fast";
  EXPECT_EQ(ReadTrainingFlags(f).status().message(),
            "--preset: unknown preset 'fast' (the presets: tuned, table2)");
}

}  // namespace
}  // namespace tag::learn
