# The learners' settings by preset, one mapping a method: the keys of
# `--ppo` (MAPPO) or `--qmix` (QMIX) over the built-in defaults, which are
# the paper's Table II.  `tag_learn train`, the `learner` service and the
# main job (`deploy/run_local.py`) take `--preset NAME` (default: tuned);
# --ppo / --qmix keys then override single values.  This file is compiled
# into the learner (services/learner/CMakeLists.txt) and read by the study
# plans' `preset:` key, so the two cannot drift.
#
# tuned: the search on equal budgets at K_U = 4 in urban
#   (docs/results/tune-2026-12-17, the GAE lambda range checked in
#   docs/results/tune-lambda-2026-12-18): every result of the README uses
#   it.  For QMIX the search kept its defaults.
# table2: the paper's Table II.  Not the default: with it both MAPPO
#   variants under-train in 5000 episodes (near maximum entropy at the end,
#   below K-Means in the standard phase: docs/results/paper-urban-2026-12-16),
#   while the tuned settings reach coverage 0.80-0.88 in greedy evaluation
#   (docs/results/tuned-2026-12-17).
tuned:
  tag-mappo: &tuned_mappo
    actor_lr: 0.000680983
    critic_lr: 0.000903398
    anneal_lr: true
    entropy_start: 0.0335077
    entropy_end: 0.00918792
    epochs: 8
    minibatch: 712
    gae_lambda: 0.82372
    huber_delta: 3.2617
  mlp-mappo: *tuned_mappo
  qmix: {}
table2:
  tag-mappo: {}
  mlp-mappo: {}
  qmix: {}
