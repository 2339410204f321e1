# The paper's training schedule (section VI): 5000 episodes with the mobility
# phases standard (< 1600), merging (< 3300) and evacuation, random failures
# during training as the spec says, 5 seeds, the Table II hyperparameters,
# the revised reward (0.1 x the raw handoff count) and the fair-comparison
# defaults (both critics 64 wide on the same information).
# In-process on a 2-core machine about 45 minutes per scenario with --jobs 2:
# run it one scenario at a time (--scenarios urban); the runner skips what is
# complete.
#
# The resilience test in the standard phase (the paper's) and in the
# evacuation phase (the one the policies were trained in last), greedy (an
# actor in evaluation) and stochastic (sampled as in training); K-Means and
# hover too, so a change of Jain's index that the model itself causes shows.
name: paper
description: the paper's schedule, 5000 episodes, 5 seeds, Table II hyperparameters
methods: [tag-mappo, mlp-mappo, qmix, kmeans, hover, random]
scenarios: [urban, suburban, rural]
seeds: [1, 2, 3, 4, 5]
episodes: 5000
envs: 8
checkpoint_every: 10
set: []
# The paper's Table II under the settings below (the built-in defaults
# these runs were made with; the learner's default is now the tuned preset).
preset: table2
ppo: []
qmix: []
resilience:
  methods: [tag-mappo, mlp-mappo, qmix, kmeans, hover]
  runs: 5
  slots: 200
  fail_slot: 100
  phase: standard
  variants: [standard-greedy, evacuation-greedy, standard-stochastic, evacuation-stochastic]
