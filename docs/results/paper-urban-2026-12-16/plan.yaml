name: paper
description: the paper's schedule, 5000 episodes, 5 seeds, Table II hyperparameters
methods:
- tag-mappo
- mlp-mappo
- qmix
- kmeans
- hover
- random
scenarios:
- urban
- suburban
- rural
seeds:
- 1
- 2
- 3
- 4
- 5
episodes: 5000
envs: 8
checkpoint_every: 10
set: []
ppo: []
qmix: []
resilience:
  methods:
  - tag-mappo
  - mlp-mappo
  - qmix
  - kmeans
  - hover
  runs: 5
  slots: 200
  fail_slot: 100
  phase: standard
  variants:
  - standard-greedy
  - evacuation-greedy
  - standard-stochastic
  - evacuation-stochastic
  seed_offset: 1000
  user_slots:
  - 0
  - 99
  - 100
  - 199
arms: {}
