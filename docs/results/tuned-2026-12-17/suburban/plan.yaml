name: tuned
description: tuned TAG-MAPPO, MLP-MAPPO and QMIX, a weak-critic control, K-Means,
  hover, random; 10 seeds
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
- 6
- 7
- 8
- 9
- 10
episodes: 5000
envs: 8
checkpoint_every: 10
set: []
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
qmix:
- lr=0.0005
- epsilon_start=1
- epsilon_end=0.05
- epsilon_anneal_share=0.4
- target_tau=0.01
- replay_episodes=64
- gradient_steps=100
resilience:
  methods:
  - tag-mappo
  - mlp-mappo
  - qmix
  - kmeans
  runs: 5
  slots: 200
  fail_slot: 100
  variants:
  - standard-greedy
  - evacuation-greedy
evaluation:
  episodes: 4
  slots: 200
  phases:
  - standard
  - merging
  - evacuation
  failures:
  - none
  - one
