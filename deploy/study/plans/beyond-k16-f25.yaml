# Beyond the paper (issue 23): K_U = 16 (deploy/configs/fleets/k16.yaml: M = 28 (K_U + 1)
# users, the side 1000 sqrt((K_U + 1) / 5) m), 25 % of the fleet failing in every
# episode that has failures (half of them, as in the paper's training), staggered in
# [50, 150]; the tuned comparison's methods and settings (plan `tuned`; not re-tuned
# for the fleet size yet), the attention actor beside the MLP one, 2000 episodes on
# the paper's phases at the same shares (merging from 640, evacuation from 1280), 5
# seeds, greedy evaluation apart from training in every phase without and with
# failures (the "one" setting here is an episode with this plan's failures).
#   /usr/bin/python3 deploy/study/experiments.py run beyond-k16-f25 --jobs 2 --scenarios urban
# Run (seeds 1-2, urban): with the spec's handoff weight nothing learns at this
# size (docs/results/beyond-2026-12-18/k16-f25-urban); see beyond-k16-f25-ho.
# Measured on 2026-12-18 (beyond-k16-f25, urban, seeds 1-2, AMD EPYC AVX-512,
# two at a time, the attention actor in the eigen engine): TAG-MAPPO 10.3 min a
# run, the attention actor 13.4, TA-GAT in range 8.8, MLP-MAPPO 9.6, QMIX 7-8;
# 51 min of training for two seeds, about 2 min of evaluation.
name: beyond-k16-f25
description: K_U = 16, 25 % failures staggered; TAG-MAPPO (MLP and attention actors, and TA-GAT over in-range neighbours), MLP-MAPPO, QMIX, K-Means, hover
methods: [tag-mappo, tag-mappo-attention, tag-mappo-in-range, mlp-mappo, qmix, kmeans, hover, random]
scenarios: [urban, suburban, rural]
seeds: [1, 2, 3, 4, 5]
episodes: 2000
envs: 8
checkpoint_every: 10
config: deploy/configs/fleets/k16.yaml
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
  tag-mappo-in-range:
    method: tag-mappo
    ppo: [critic_neighbours=in_range]
    description: TA-GAT over the neighbours within R_comm only (at 1844 m, R_comm 500 m splits the fleet)
resilience:
  methods: [tag-mappo, tag-mappo-attention, tag-mappo-in-range, mlp-mappo, qmix, kmeans]
  runs: 5
  slots: 200
  fail_slot: 100
  variants: [standard-greedy, evacuation-greedy]
evaluation:
  episodes: 4
  slots: 200
  phases: [standard, merging, evacuation]
  failures: [none, one]
