"""tagenv: the TAG-MAPPO network simulator from Python.

    import tagenv
    env = tagenv.parallel_env(scenario="urban")       # PettingZoo Parallel API
    vec = tagenv.vector_env(8, scenario="urban")       # Gymnasium's vector API, stepped in C++

Both run the C++ simulator (envsim_core) with the same scenarios, YAML files
and `--set` keys as the `envsim` and `tag_learn` commands, and the same seed
rules: episode n of a run of seed S is the episode `envsim run --seed S`
records as episode n.  README section "The simulator from Python".
"""
from . import _core
from ._core import Policy, episode_seed, load_config, make_controller, metric_names, num_actions
from .parallel import TagParallelEnv, parallel_env, raw_env
from .presets import learner_settings
from .vector import TagVectorEnv, vector_env

__all__ = ["parallel_env", "raw_env", "vector_env", "TagParallelEnv", "TagVectorEnv", "Policy",
           "make_controller", "load_config", "episode_seed", "metric_names", "num_actions",
           "learner_settings"]
