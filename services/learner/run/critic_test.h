// The offline critic test (tag_learn critic-test): what TA-GAT is meant to be
// better at, apart from the noise of training.  A frozen policy (a trained
// policy.tagw) flies episodes in which one UAV fails (sampled as in training,
// ChooseAction); every critic architecture is fitted from scratch to the
// same episodes with the same number of steps against the discounted Monte
// Carlo return of the team reward, then scored on held-out episodes by the
// explained variance 1 - Var(G - V) / Var(G), overall and over the 30 slots
// after the failure.
#ifndef SERVICES_LEARNER_RUN_CRITIC_TEST_H_
#define SERVICES_LEARNER_RUN_CRITIC_TEST_H_

#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"
#include "services/envsim/env/sim_config.h"
#include "services/learner/mappo/mappo_config.h"

namespace tag::learn {

struct CriticTestOptions {
  std::string policy_file;            // the frozen actor (a PolicyBlob)
  std::string policy_arch = "mlp";
  int episodes = 320;                 // collected in iterations of num_envs
  int num_envs = 8;
  double held_out = 0.25;             // share of the iterations kept for scoring
  uint64_t seed = 0;                  // episodes and choices (common/seeds.h), fits
  int steps = 2000;                   // optimiser steps per critic
  int minibatch = 256;
  std::vector<std::string> critics = {"tag", "mlp"};  // and e.g. an MLP critic of width 8
};

struct CriticTestResult {
  std::string critic;                 // "tag", "mlp", or "mlp-w<width>"
  int critic_hidden = 64;
  double explained_variance = 0;      // held out, over every agent-slot that acted
  double explained_variance_after_failure = 0;
  double final_train_loss = 0;        // mean Huber loss of the last 100 steps
  int64_t train_samples = 0, test_samples = 0, test_samples_after_failure = 0;
};

// Runs the test; `critics` entries are "tag", "mlp" or "mlp-w<width>" (the
// MLP critic at another hidden width: the deliberately weak control).
StatusOr<std::vector<CriticTestResult>> RunCriticTest(const envsim::SimConfig& sim,
                                                      const CriticTestOptions& opt,
                                                      const PpoConfig& ppo);

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_RUN_CRITIC_TEST_H_
