# A first look at the whole study: 1000 episodes instead of 5000 (the three
# mobility phases scaled to the same shares: merging from episode 320,
# evacuation from 660), 3 seeds instead of 5, every method and scenario.
# In-process on this 2-core machine: about 25 minutes, one run at a time.
#
# The MAPPO learning rates are raised for the short horizon (the paper's
# Table II values, `paper.yaml`, need about 2000 episodes to reach the same
# coverage: docs/learning-check/README.md); both MAPPO methods get the same.
name: quick
description: 1000 episodes, 3 seeds, all methods and scenarios, tuned MAPPO learning rates
methods: [tag-mappo, mlp-mappo, qmix, kmeans, hover, random]
scenarios: [urban, suburban, rural]
seeds: [1, 2, 3]
episodes: 1000
envs: 8
checkpoint_every: 10
set:
  - phase.merging_from_episode=320
  - phase.evacuation_from_episode=660
# The paper's Table II under the settings below (the built-in defaults
# these runs were made with; the learner's default is now the tuned preset).
preset: table2
ppo:
  - actor_lr=1e-3
  - entropy_start=0.01
  - entropy_end=0.001
qmix: []
resilience:
  methods: [tag-mappo, mlp-mappo, qmix, kmeans]
  runs: 5          # episodes per (method, scenario, seed)
  slots: 200
  fail_slot: 100   # a random UAV fails at t = 100
  phase: standard
