# The hyperparameter search of the tuned comparison, run with
#   /usr/bin/python3 deploy/study/experiments.py tune tune
# Every learning method gets the same budget: `trials` trials, each trained
# on the schedule of 1440 episodes (the paper's three phases at the same
# shares: merging from 32 %, evacuation from 66 %), successive halving from
# 480 episodes by a factor 3 (a third of the trials go on to 1440), scored by
# the greedy evaluation reward averaged over the three phases, without and
# with a failure, on evaluation seeds apart from training
# (deploy/tagtools/tuning.py).  Tuning seeds 101 and 102 are disjoint from the final
# comparison's seeds (1-10).  Resumable: the search is runs/tune/optuna.db.
name: tune
description: equal-budget search for TAG-MAPPO, MLP-MAPPO and QMIX (urban, 1440 episodes a trial)
methods: [tag-mappo, mlp-mappo, qmix]
scenarios: [urban]
seeds: [101, 102]
episodes: 1440
envs: 8
checkpoint_every: 10
set:
  - phase.merging_from_episode=461
  - phase.evacuation_from_episode=950
tune:
  scenario: urban
  seeds: [101, 102]
  episodes: 1440
  min_episodes: 480
  reduction_factor: 3
  trials: 16
  methods: [tag-mappo, mlp-mappo, qmix]
evaluation:
  episodes: 2
  slots: 200
  phases: [standard, merging, evacuation]
  failures: [none, one]
