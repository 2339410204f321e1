name: control
description: tuned TAG-MAPPO and MLP-MAPPO against a weak-critic control, 1440 episodes,
  5 seeds
methods:
- tag-mappo
- mlp-mappo
- mlp-critic-w8
- kmeans
- hover
- random
scenarios:
- urban
seeds:
- 1
- 2
- 3
- 4
- 5
episodes: 1440
envs: 8
checkpoint_every: 10
set:
- phase.merging_from_episode=461
- phase.evacuation_from_episode=950
method_ppo:
  tag-mappo:
  - actor_lr=0.000680983
  - critic_lr=0.000903398
  - anneal_lr=true
  - entropy_start=0.0335077
  - entropy_end=0.00918792
  - epochs=8
  - minibatch=712
  - gae_lambda=0.82372
  - huber_delta=3.2617
  mlp-mappo:
  - actor_lr=0.000680983
  - critic_lr=0.000903398
  - anneal_lr=true
  - entropy_start=0.0335077
  - entropy_end=0.00918792
  - epochs=8
  - minibatch=712
  - gae_lambda=0.82372
  - huber_delta=3.2617
arms:
  mlp-critic-w8:
    method: mlp-mappo
    ppo:
    - critic_hidden=8
    description: the positive control, a critic 8 wide
resilience:
  methods:
  - tag-mappo
  - mlp-mappo
  - mlp-critic-w8
  - kmeans
  runs: 5
  slots: 200
  fail_slot: 100
  phase: standard
  seed_offset: 1000
  user_slots:
  - 0
  - 99
  - 100
  - 199
  variants:
  - standard-greedy
evaluation:
  episodes: 4
  slots: 200
  seed_offset: 100000
  phases:
  - standard
  - merging
  - evacuation
  failures:
  - none
  - one
  points: all
  snapshots: 10
ppo: []
qmix: []
