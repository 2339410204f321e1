# Which parts of TA-GAT change what, on urban (issue "A fair test of the
# paper's claims"). Every arm trains on the same 5 seeds, so each is compared
# with TAG-MAPPO seed by seed (deploy/study/ablations.py: paired differences with
# 95 % confidence intervals).
#
# 1000 episodes on the quick plan's scaled schedule (merging from 320,
# evacuation from 660) with its learning rates (actor 1e-3, entropy
# 0.01 -> 0.001): the paper's Table II rates need about 2000 episodes to
# reach the same coverage (docs/learning-check/README.md). The revised
# reward (0.1 x the raw handoff count) and the new defaults: both critics
# 64 wide on the same information, TA-GAT attending to every active node.
#
# The resilience test runs in the evacuation phase, the one each policy was
# trained in last, so it measures recovery and not transfer.
name: ablations
description: urban, 5 seeds, 1000 episodes; TAG-MAPPO against each of its parts switched
methods: [tag-mappo, tag-in-range, tag-no-ego-skip, tag-ros-actor, tag-attention-actor,
          mlp-mappo, tag-untrained-critic]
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
  tag-in-range:
    method: tag-mappo
    description: the critic attends only to UAVs within R_comm (the paper's ego-graph drawing)
    ppo: [critic_neighbours=in_range]
  tag-no-ego-skip:
    method: tag-mappo
    description: the fusion without W_self h_k
    ppo: [ego_skip=false]
  tag-ros-actor:
    method: tag-mappo
    description: ROS on the actor's neighbour slots
    ppo: [ros_actor=true]
  tag-attention-actor:
    method: tag-mappo
    description: the attention actor instead of the MLP
    ppo: [actor=attention]
  tag-untrained-critic:
    method: tag-mappo
    description: "the critic never learns (critic_lr 0): how much any critic matters"
    ppo: [critic_lr=0]
resilience:
  methods: [tag-mappo, tag-in-range, tag-no-ego-skip, tag-ros-actor, tag-attention-actor,
            mlp-mappo, tag-untrained-critic]
  runs: 5
  slots: 200
  fail_slot: 100
  phase: evacuation
