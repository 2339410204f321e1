name: ablations
description: urban, 5 seeds, 1000 episodes; TAG-MAPPO against each of its parts switched
methods:
- tag-mappo
- tag-in-range
- tag-no-ego-skip
- tag-ros-actor
- tag-attention-actor
- mlp-mappo
- tag-untrained-critic
scenarios:
- urban
seeds:
- 1
- 2
- 3
- 4
- 5
episodes: 1000
envs: 8
checkpoint_every: 10
set:
- phase.merging_from_episode=320
- phase.evacuation_from_episode=660
ppo:
- actor_lr=1e-3
- entropy_start=0.01
- entropy_end=0.001
arms:
  tag-in-range:
    method: tag-mappo
    description: the critic attends only to UAVs within R_comm (the paper's ego-graph
      drawing)
    ppo:
    - critic_neighbours=in_range
  tag-no-ego-skip:
    method: tag-mappo
    description: the fusion without W_self h_k
    ppo:
    - ego_skip=false
  tag-ros-actor:
    method: tag-mappo
    description: ROS on the actor's neighbour slots
    ppo:
    - ros_actor=true
  tag-attention-actor:
    method: tag-mappo
    description: the attention actor instead of the MLP
    ppo:
    - actor=attention
  tag-untrained-critic:
    method: tag-mappo
    description: 'the critic never learns (critic_lr 0): how much any critic matters'
    ppo:
    - critic_lr=0
resilience:
  methods:
  - tag-mappo
  - tag-in-range
  - tag-no-ego-skip
  - tag-ros-actor
  - tag-attention-actor
  - mlp-mappo
  - tag-untrained-critic
  runs: 5
  slots: 200
  fail_slot: 100
  phase: evacuation
  seed_offset: 1000
  user_slots:
  - 0
  - 99
  - 100
  - 199
qmix: []
