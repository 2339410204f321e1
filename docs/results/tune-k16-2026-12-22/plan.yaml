# A brief search at K_U = 16, on the task of beyond-k16-f25-ho: 16 UAVs and 476 users
# (deploy/configs/fleets/k16.yaml), 25 % of the fleet failing staggered in half
# the episodes, the handoff weight scaled to the paper's users (0.1 x 140 / 476).
# As the tune plan (deploy/tagtools/tuning.py): the same budget for TAG-MAPPO
# and MLP-MAPPO, successive halving from 320 episodes by a factor 3 up to 960
# (the phases at the paper's shares), scored by the greedy evaluation reward
# over the three phases without and with the plan's failures; Table II, the
# quick settings and the K_U = 4 tuning (below) enqueued first.  The trials' minibatches are split over
# the 200 x 16 x 8 agent-slots of an update.
#   /usr/bin/python3 deploy/study/experiments.py tune tune-k16 --methods tag-mappo
#   /usr/bin/python3 deploy/study/experiments.py tune tune-k16 --methods mlp-mappo
# Run 2026-12-22 (docs/results/tune-k16-2026-12-22; AMD EPYC AVX-512, 2 vCPUs):
# 27 min for TAG-MAPPO, 38 for MLP-MAPPO beside other work.  TAG-MAPPO's
# pick: the K_U = 4 tuning (trial 2); MLP-MAPPO's: Table II (trial 0), checked
# on the full protocol as the arm mlp-mappo-tuned-k16 of beyond-k16-f25-ho.
name: tune-k16
description: equal-budget search for TAG-MAPPO and MLP-MAPPO at K_U = 16 (urban, 25 % failures, the handoff weight scaled; 960 episodes a trial)
methods: [tag-mappo, mlp-mappo]
scenarios: [urban]
seeds: [101, 102]
episodes: 960
envs: 8
checkpoint_every: 10
config: deploy/configs/fleets/k16.yaml
set:
  - phase.merging_from_episode=307
  - phase.evacuation_from_episode=634
  - failure.share=0.25
  - failure.staggered=true
  - reward.handoff_weight=0.0294118
tune:
  scenario: urban
  seeds: [101, 102]
  episodes: 960
  min_episodes: 320
  reduction_factor: 3
  trials: 12
  methods: [tag-mappo, mlp-mappo]
  enqueue_mappo:
    # the settings tuned at K_U = 4 that the beyond-k16 plans fly
    # (docs/results/tune-lambda-2026-12-18, trial 13), their minibatch of 712
    # agent-slots the nearest the space holds at K_U = 16: 25 minibatches of
    # 1024 (36 would be 712); as tune-k8 did at 8.
    - {actor_lr: 0.0006809834605199898, critic_lr: 0.0009033981693514593, anneal_lr: true,
       entropy_schedule: annealed, entropy_start: 0.03350765866174034,
       entropy_end_share: 0.2742037245771166, epochs: 8, minibatches: 25,
       gae_lambda: 0.823719689732598, huber_delta: 3.2616999879935413}
evaluation:
  episodes: 2
  slots: 200
  phases: [standard, merging, evacuation]
  failures: [none, one]
