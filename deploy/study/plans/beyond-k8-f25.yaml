# Beyond the paper (issue 23): K_U = 8 (deploy/configs/fleets/k8.yaml: M = 28 (K_U + 1)
# users, the side 1000 sqrt((K_U + 1) / 5) m), 25 % of the fleet failing in every
# episode that has failures (half of them, as in the paper's training), staggered in
# [50, 150]; the tuned comparison's methods and settings (plan `tuned`; not re-tuned
# for the fleet size yet), the attention actor beside the MLP one, 2000 episodes on
# the paper's phases at the same shares (merging from 640, evacuation from 1280), 5
# seeds, greedy evaluation apart from training in every phase without and with
# failures (the "one" setting here is an episode with this plan's failures).
#   /usr/bin/python3 deploy/study/experiments.py run beyond-k8-f25 --jobs 2 --scenarios urban
# Cost per run grows with (K_U + 1) M links a slot (2268 here against 700 at
# K_U = 4) and with K_U agents in the update. Run 2026-12-18 in urban (5 seeds,
# 71 min of training two at a time): docs/results/beyond-2026-12-18/k8-f25-urban/.
# The in-range arm (added 2026-12-21, after urban was run) is run outside urban:
#   ... run beyond-k8-f25 --jobs 2 --scenarios suburban --methods tag-mappo-in-range
name: beyond-k8-f25
description: K_U = 8, 25 % failures staggered; TAG-MAPPO (MLP and attention actors, and TA-GAT over in-range neighbours), MLP-MAPPO, QMIX, K-Means, hover
methods: [tag-mappo, tag-mappo-attention, tag-mappo-in-range, tag-mappo-tuned-k8, mlp-mappo, mlp-mappo-tuned-k8, qmix, kmeans, hover, random]
scenarios: [urban, suburban, rural]
seeds: [1, 2, 3, 4, 5]
episodes: 2000
envs: 8
checkpoint_every: 10
config: deploy/configs/fleets/k8.yaml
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
    description: TA-GAT over the neighbours within R_comm only (at 1342 m, R_comm 500 m splits the fleet)
  # The settings the brief search at K_U = 8 picks for both (plan tune-k8,
  # docs/results/tune-k8-2026-12-22: its `quick` trial), against the K_U = 4
  # tuning above, on this plan's protocol (added 2026-12-22, run in urban):
  #   ... run beyond-k8-f25 --jobs 2 --scenarios urban \
  #       --methods tag-mappo,mlp-mappo,tag-mappo-tuned-k8,mlp-mappo-tuned-k8,kmeans,hover,random
  tag-mappo-tuned-k8:
    method: tag-mappo
    ppo: &tuned_k8 [actor_lr=0.001, critic_lr=0.0005, anneal_lr=true, entropy_start=0.01,
                    entropy_end=0.001, epochs=10, minibatch=512, gae_lambda=0.95, huber_delta=2]
    description: TAG-MAPPO with the settings tuned at K_U = 8 (tune-k8)
  mlp-mappo-tuned-k8:
    method: mlp-mappo
    ppo: *tuned_k8
    description: MLP-MAPPO with the settings tuned at K_U = 8 (tune-k8)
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
