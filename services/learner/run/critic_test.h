// The offline critic test (tag_learn critic-test): what TA-GAT is meant to be
// better at, apart from the noise of training.  A frozen policy (a trained
// policy.tagw) flies episodes in which one UAV fails (sampled as in training,
// ChooseAction); every critic architecture is fitted from scratch to the
// same episodes with the same number of steps against the discounted Monte
// Carlo return of the team reward, then scored on held-out episodes by the
// explained variance 1 - Var(G - V) / Var(G), overall and over the 30 slots
// after the failure.  How long to fit is decided by the data, not fixed:
// the last `validation` share of the fitting iterations is scored every
// `check_every` steps, the fit stops after `patience` checks without a
// better score, and the critic of the best check is the one tested (a fixed
// step count let the wide critics overfit few episodes and the weak control
// come out ahead, docs/results/critic-test-2026-12-17).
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
  int steps = 2000;                   // optimiser steps per critic, at most
  int minibatch = 256;
  // Early stopping: 0 fits exactly `steps` steps on every fitting iteration.
  double validation = 0.2;            // share of the fitting iterations
  int check_every = 100;              // steps between validation scores
  int patience = 5;                   // checks without a better score
  std::vector<std::string> critics = {"tag", "mlp"};  // and e.g. an MLP critic of width 8
};

struct CriticTestResult {
  std::string critic;                 // "tag", "mlp", or "mlp-w<width>"
  int critic_hidden = 64;
  double explained_variance = 0;      // held out, over every agent-slot that acted
  double explained_variance_after_failure = 0;
  double final_train_loss = 0;        // mean Huber loss of the 100 steps up to the tested critic
  int steps = 0;                      // the tested critic's steps (the best check's)
  int steps_run = 0;                  // steps fitted before stopping
  double validation_explained_variance = 0;  // of the tested critic (0 without validation)
  int64_t train_samples = 0, validation_samples = 0, test_samples = 0,
          test_samples_after_failure = 0;
};

// Runs the test; `critics` entries are "tag", "mlp" or "mlp-w<width>" (the
// MLP critic at another hidden width: the deliberately weak control).
StatusOr<std::vector<CriticTestResult>> RunCriticTest(const envsim::SimConfig& sim,
                                                      const CriticTestOptions& opt,
                                                      const PpoConfig& ppo);

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_RUN_CRITIC_TEST_H_
