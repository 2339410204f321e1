# Does the faster simulator (AVX-512 clones of the channel kernel, the
# vectorised MT19937-64, the observation's one-pass served sums) train as the
# simulator before it (the binaries of fbb3269)?  The engine's words are the
# same (tested) and the observation change is bit-identical; the AVX-512
# variants of libmvec's exp/asin/log/sin/cos round differently from the AVX2
# ones in about 1 result of 300 (by at most 4e-15 relative), so the runs may
# part and must agree within seed noise (issue "Learner twice as fast": 3
# seeds or more, mean coverage over the last 20 %).  Run it twice, once per
# build, with the same plan:
#   deploy/study/experiments.py --runs-root runs/sim-old --bin-dir OLD_BUILD --stage train run simulator
#   deploy/study/experiments.py --runs-root runs/sim-new --bin-dir NEW_BUILD --stage train run simulator
# The schedule of the engine plan (1000 episodes, urban, merging from 320,
# evacuation from 660, the quick plan's learning rates).
name: simulator
description: urban, 3 seeds, 1000 episodes, TAG-MAPPO; one build of the simulator against another
methods: [tag-mappo]
scenarios: [urban]
seeds: [1, 2, 3]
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
