# The paper's schedule and hyperparameters (as paper.yaml) on the urban
# scenario only: the scenario of most of the paper's claims (energy
# efficiency against K-Means, Jain's index after the failure).  About 1 hour
# one run at a time on a 2-core machine; --jobs 2 about 40 minutes.
name: paper-urban
description: the paper's schedule (5000 episodes, Table II), urban only, 5 seeds
methods: [tag-mappo, mlp-mappo, qmix, kmeans, hover, random]
scenarios: [urban]
seeds: [1, 2, 3, 4, 5]
episodes: 5000
envs: 8
checkpoint_every: 10
set: []
ppo: []
qmix: []
resilience:
  methods: [tag-mappo, mlp-mappo, qmix, kmeans]
  runs: 5
  slots: 200
  fail_slot: 100
  phase: standard
