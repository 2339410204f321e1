# A brief search at K_U = 8, on the task of beyond-k8-f25: 8 UAVs and 252 users
# (deploy/configs/fleets/k8.yaml), 25 % of the fleet failing staggered in half
# the episodes, the spec's handoff weight.  As tune-k16 (deploy/tagtools/tuning.py):
# the same budget for TAG-MAPPO and MLP-MAPPO, successive halving from 320
# episodes by a factor 3 up to 960 (the phases at the paper's shares), scored
# by the greedy evaluation reward over the three phases without and with the
# plan's failures.  Enqueued first: Table II, the quick settings, and the
# settings tuned at K_U = 4 that every beyond plan flies (plan `tuned`: 18
# minibatches of the 200 x 8 x 8 agent-slots of an update are its minibatch
# of 712), so the search says how far the K_U = 4 tuning is from the best it
# finds at 8 on one budget.
#   /usr/bin/python3 deploy/study/experiments.py tune tune-k8 --methods tag-mappo
#   /usr/bin/python3 deploy/study/experiments.py tune tune-k8 --methods mlp-mappo
name: tune-k8
description: equal-budget search for TAG-MAPPO and MLP-MAPPO at K_U = 8 (urban, 25 % failures; 960 episodes a trial), the K_U = 4 tuning enqueued
methods: [tag-mappo, mlp-mappo]
scenarios: [urban]
seeds: [101, 102]
episodes: 960
envs: 8
checkpoint_every: 10
config: deploy/configs/fleets/k8.yaml
set:
  - phase.merging_from_episode=307
  - phase.evacuation_from_episode=634
  - failure.share=0.25
  - failure.staggered=true
tune:
  scenario: urban
  seeds: [101, 102]
  episodes: 960
  min_episodes: 320
  reduction_factor: 3
  trials: 12
  methods: [tag-mappo, mlp-mappo]
  enqueue_mappo:
    # the K_U = 4 search's best (docs/results/tune-lambda-2026-12-18, trial 13)
    - {actor_lr: 0.0006809834605199898, critic_lr: 0.0009033981693514593, anneal_lr: true,
       entropy_schedule: annealed, entropy_start: 0.03350765866174034,
       entropy_end_share: 0.2742037245771166, epochs: 8, minibatches: 18,
       gae_lambda: 0.823719689732598, huber_delta: 3.2616999879935413}
evaluation:
  episodes: 2
  slots: 200
  phases: [standard, merging, evacuation]
  failures: [none, one]
