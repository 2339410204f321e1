name: beyond-k16-f25-ho
description: K_U = 16, 25 % failures staggered, the handoff weight scaled to the paper's
  users; TAG-MAPPO (MLP and attention actors, and TA-GAT over in-range neighbours),
  MLP-MAPPO, QMIX, K-Means, hover
methods:
- tag-mappo
- tag-mappo-attention
- tag-mappo-in-range
- mlp-mappo
- mlp-mappo-tuned-k16
- qmix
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
episodes: 2000
envs: 8
checkpoint_every: 10
config: deploy/configs/fleets/k16.yaml
set:
- phase.merging_from_episode=640
- phase.evacuation_from_episode=1280
- failure.share=0.25
- failure.staggered=true
- reward.handoff_weight=0.0294118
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
arms:
  tag-mappo-attention:
    method: tag-mappo
    ppo:
    - actor=attention
    description: TAG-MAPPO with the attention actor (size-free weights)
  tag-mappo-in-range:
    method: tag-mappo
    ppo:
    - critic_neighbours=in_range
    description: TA-GAT over the neighbours within R_comm only (at 1844 m, R_comm
      500 m splits the fleet)
  mlp-mappo-tuned-k16:
    method: mlp-mappo
    ppo:
    - actor_lr=0.0001
    - critic_lr=0.0005
    - anneal_lr=true
    - entropy_start=0.1
    - entropy_end=0.01
    - epochs=10
    - minibatch=1024
    - gae_lambda=0.95
    - huber_delta=2
    description: MLP-MAPPO with the setting tuned at K_U = 16 (tune-k16; Table II)
resilience:
  methods:
  - tag-mappo
  - tag-mappo-attention
  - tag-mappo-in-range
  - mlp-mappo
  - qmix
  - kmeans
  runs: 5
  slots: 200
  fail_slot: 100
  variants:
  - standard-greedy
  - evacuation-greedy
  phase: standard
  seed_offset: 1000
  user_slots:
  - 0
  - 99
  - 100
  - 199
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
  fleets: {}
ppo: []
