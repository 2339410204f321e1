# Does the learner's eigen engine (the default: hand-written forward and
# backward, nets/eigen_backprop.h) learn as the libtorch engine (autograd) it
# replaces?  The maths is the same; only the order of float sums differs, so
# the two may part after the first update and must agree within seed noise
# (issue "Learner twice as fast": 3 seeds or more, mean coverage over the last 20 %).
# Paired by seed: deploy/study/ablations.py runs/engine --reference tag-mappo.
#
# The ablation plan's schedule (1000 episodes, urban, merging from 320,
# evacuation from 660, the quick plan's learning rates), TAG-MAPPO and
# MLP-MAPPO under both engines.
name: engine
description: urban, 5 seeds, 1000 episodes; the eigen engine against libtorch autograd
methods: [tag-mappo, tag-libtorch, mlp-mappo, mlp-libtorch]
scenarios: [urban]
seeds: [1, 2, 3, 4, 5]
episodes: 1000
envs: 8
checkpoint_every: 10
set:
  - phase.merging_from_episode=320
  - phase.evacuation_from_episode=660
# The paper's Table II under the settings below (the built-in defaults
# these runs were made with; the learner's default is now the tuned preset).
preset: table2
ppo:
  - actor_lr=1e-3
  - entropy_start=0.01
  - entropy_end=0.001
arms:
  tag-libtorch:
    method: tag-mappo
    description: TAG-MAPPO with LibTorch autograd (the engine before eigen)
    ppo: [engine=libtorch]
  mlp-libtorch:
    method: mlp-mappo
    description: MLP-MAPPO with LibTorch autograd
    ppo: [engine=libtorch]
resilience:
  methods: [tag-mappo, tag-libtorch, mlp-mappo, mlp-libtorch]
  runs: 5
  slots: 200
  fail_slot: 100
  phase: evacuation
