# The tuned comparison: every learning method with the settings
# its own search found on equal budgets (plan `tune`, search of 68b5907:
# docs/results/tune-2026-12-17/), 10 fresh seeds (the search's were 101 and
# 102), the paper's schedule, greedy evaluation apart from training at 10
# points in every phase without and with a failure, and a positive control:
# MLP-MAPPO with a critic 8 wide (its other settings MLP-MAPPO's tuned ones),
# a deliberately weaker critic that must come out measurably worse for this
# setup to be able to tell critics apart at all; and (added after urban seeds
# 1-5, where the 8-wide critic was not worse) a critic that never learns
# (critic_lr = 0): how large must a critic's defect be to show in the policy?
#   /usr/bin/python3 deploy/study/experiments.py run tuned --jobs 2 --scenarios urban --seeds 1,2,3,4,5
# (a part at a time; each part's results go to docs/results/tuned-<date>/).
# Cost measured on this project's 2-vCPU machines (2026-12-17, AVX2): a
# tuned 5000-episode urban run takes 246 s (TAG-MAPPO) and 157 s (MLP-MAPPO)
# two at a time; QMIX about 500 s; so a seed of the four learned entries is
# about 9 minutes with --jobs 2, and 5 seeds of one scenario about 45 min
# plus the evaluation stage.
name: tuned
description: tuned TAG-MAPPO, MLP-MAPPO and QMIX, a weak-critic control, K-Means, hover, random; 10 seeds
methods: [tag-mappo, mlp-mappo, qmix, mlp-critic-w8, mlp-critic-frozen, kmeans, hover, random]
scenarios: [urban, suburban, rural]
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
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
arms:
  mlp-critic-w8:
    method: mlp-mappo
    ppo: [critic_hidden=8]
    description: the positive control, a critic 8 wide
  mlp-critic-frozen:
    method: mlp-mappo
    ppo: [critic_lr=0]
    description: the stronger control, a critic that never learns (its initial weights)
resilience:
  methods: [tag-mappo, mlp-mappo, qmix, mlp-critic-w8, kmeans]
  runs: 5
  slots: 200
  fail_slot: 100
  variants: [standard-greedy, evacuation-greedy]
evaluation:
  episodes: 4
  slots: 200
  phases: [standard, merging, evacuation]
  failures: [none, one]
