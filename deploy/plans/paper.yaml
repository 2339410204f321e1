# The paper's training schedule (section VI): 5000 episodes with the mobility
# phases standard (< 1600), merging (< 3300) and evacuation, random failures
# during training as the spec says, 5 seeds, the Table II hyperparameters.
# In-process on a 2-core machine: about 3 hours one run at a time
# (the quick plan took 1309 s: x5 episodes, x5/3 seeds); --jobs 2 may shorten it.
name: paper
description: the paper's schedule, 5000 episodes, 5 seeds, Table II hyperparameters
methods: [tag-mappo, mlp-mappo, qmix, kmeans, hover, random]
scenarios: [urban, suburban, rural]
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
