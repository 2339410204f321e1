#!/usr/bin/python3
"""PettingZoo's own API tests on tagenv, run by hand (PettingZoo and
Gymnasium are not Debian packages, so not in CTest):

    # clones of Farama-Foundation/PettingZoo, Gymnasium and Farama-Notifications in DIR
    PYTHONPATH=build/python /usr/bin/python3 tests/python/pettingzoo_check.py DIR

With them importable, tagenv's ParallelEnv subclasses pettingzoo.ParallelEnv
and uses Gymnasium's spaces; this checks that it does, then runs
parallel_api_test and parallel_seed_test, with a failure in every episode so
the dead-agent path is exercised."""
import os
import sys
import warnings

farama = sys.argv[1]
for repo in ("PettingZoo", "Gymnasium", "Farama-Notifications"):
    sys.path.insert(0, os.path.join(farama, repo))

import gymnasium  # noqa: E402
import pettingzoo  # noqa: E402
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

import tagenv  # noqa: E402

print(f"pettingzoo {pettingzoo.__version__}, gymnasium {gymnasium.__version__}")
SETTINGS = {"failure.probability": 1}
env = tagenv.parallel_env("urban", settings=SETTINGS)
assert isinstance(env, pettingzoo.ParallelEnv), type(env).__mro__
assert isinstance(env.observation_space("uav_0"), gymnasium.spaces.Box)
assert isinstance(env.action_space("uav_0"), gymnasium.spaces.Discrete)
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    parallel_api_test(env, num_cycles=1000)
    parallel_seed_test(lambda: tagenv.parallel_env("urban", settings=SETTINGS), num_cycles=500)
    print("Passed Parallel seed test")
if caught:
    for w in caught:
        print("warning:", w.message)
    sys.exit(1)
print("no warnings")
