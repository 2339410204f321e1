# Beyond the paper (issue 23, item 3): fleet sizes never seen in training.
# Every run trains on fleets of varied size, a size drawn per episode in 4..8
# in the 8-UAV layout (deploy/configs/fleets/k4-8.yaml: the other UAVs stay
# grounded from slot 0), 25 % of the flying fleet failing, staggered, in the
# episodes with failures; the tuned settings of plan `tuned` (not re-tuned
# for varied fleets). The final policies are then flown without further
# training at fixed fleets: 4 and 8 (inside the range trained on) and 12
# (outside it: zero-shot), each in its own scaled layout (k4/k8/k12.yaml).
# Only the attention actor and the built-in controllers can fly another
# fleet size; the MLP actors and QMIX fly k8 only (the same uav.count as in
# training) and are marked "cannot fly" at 4 and 12 in the tables.
#   /usr/bin/python3 deploy/study/experiments.py run beyond-zero-shot --jobs 2 --scenarios urban
name: beyond-zero-shot
description: trained on 4..8 UAVs, flown at 4, 8 and 12 (zero-shot); attention actor against MLP actors, QMIX, K-Means, hover
methods: [tag-mappo-attention, tag-mappo, mlp-mappo, qmix, kmeans, hover]
scenarios: [urban, suburban, rural]
seeds: [1, 2, 3, 4, 5]
episodes: 2000
envs: 8
checkpoint_every: 10
config: deploy/configs/fleets/k4-8.yaml
set:
  - phase.merging_from_episode=640
  - phase.evacuation_from_episode=1280
  - failure.share=0.25
  - failure.staggered=true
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
    ppo: [actor=attention]
    description: TAG-MAPPO with the attention actor (size-free weights)
resilience:
  methods: [tag-mappo-attention, tag-mappo, mlp-mappo, kmeans]
  runs: 5
  slots: 200
  fail_slot: 100
  variants: [standard-greedy]
evaluation:
  episodes: 4
  slots: 200
  phases: [standard, merging, evacuation]
  failures: [none, one]
  fleets:
    k4: deploy/configs/fleets/k4.yaml
    k8: deploy/configs/fleets/k8.yaml
    k12: deploy/configs/fleets/k12.yaml
