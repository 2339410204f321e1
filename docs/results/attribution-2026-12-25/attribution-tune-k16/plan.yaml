# The attribution study's tuning at K_U = 16 (docs/results/attribution-2026-12-25/PROTOCOL.md):
# the search of tune-k16 (the same task, budget, seeds and sampler) for the
# three learners it did not have.  The task: urban, 16 UAVs, 476 users
# (deploy/configs/fleets/k16.yaml), a quarter of the fleet failing
# staggered in half the episodes, the handoff weight scaled to the paper's
# users (0.1 x 140 / 476).  12 trials a learner, successive halving from 320
# episodes by a factor 3 up to 960, tuning seeds 101-102; Table II, `quick`
# and the K_U = 4 tuning enqueued first.  tag-mappo's and mlp-mappo's
# searches are tune-k16's own (docs/results/tune-k16-2026-12-22/optuna.db,
# copied in as runs/attribution-tune-k16/optuna.db before the first run):
# the same plan, so their 12 trials count and none is added.
#   cp docs/results/tune-k16-2026-12-22/optuna.db runs/attribution-tune-k16/
#   /usr/bin/python3 deploy/study/experiments.py tune attribution-tune-k16 --methods tag-mappo-mean
#   ... --methods mlp-mappo-as, then --methods mlp-mappo-as-narrow
name: attribution-tune-k16
description: equal-budget search at K_U = 16 for the attribution study's five learners (urban, 25 % failures, the handoff weight scaled; 960 episodes a trial)
methods: [tag-mappo, mlp-mappo, tag-mappo-mean, mlp-mappo-as, mlp-mappo-as-narrow]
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
arms:
  tag-mappo-mean:
    method: tag-mappo
    ppo: [critic_pool=mean]
    description: TA-GAT with its attention replaced by the mean of the same neighbour embeddings (no W_Q, W_K)
  mlp-mappo-as:
    method: mlp-mappo
    ppo: [critic_state=agent_specific, critic_input_norm=true]
    description: the MLP critic over the agent-specific state (own features first, the others relative to it), inputs normalised by running mean/std
  mlp-mappo-as-narrow:
    method: mlp-mappo
    ppo: [critic_state=agent_specific, critic_input_norm=true, critic_hidden=20]
    description: mlp-mappo-as 20 wide, TA-GAT's parameter count (45.0k against 45.2k)
tune:
  scenario: urban
  seeds: [101, 102]
  episodes: 960
  min_episodes: 320
  reduction_factor: 3
  trials: 12
  methods: [tag-mappo, mlp-mappo, tag-mappo-mean, mlp-mappo-as, mlp-mappo-as-narrow]
  enqueue_mappo:
    - {actor_lr: 0.0006809834605199898, critic_lr: 0.0009033981693514593, anneal_lr: true,
       entropy_schedule: annealed, entropy_start: 0.03350765866174034,
       entropy_end_share: 0.2742037245771166, epochs: 8, minibatches: 25,
       gae_lambda: 0.823719689732598, huber_delta: 3.2616999879935413}
evaluation:
  episodes: 2
  slots: 200
  phases: [standard, merging, evacuation]
  failures: [none, one]
