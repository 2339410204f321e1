#!/usr/bin/python3
"""tagenv's vector env against Gymnasium's own vector machinery, run by hand
(Gymnasium is not a Debian package, so not in CTest):

    # clones of Farama-Foundation/Gymnasium and Farama-Notifications in DIR
    PYTHONPATH=build/python /usr/bin/python3 tests/python/gymnasium_check.py DIR

1. With Gymnasium importable, tagenv.vector_env is a gymnasium.vector.VectorEnv
   whose spaces are Gymnasium's, its batched spaces batch_space's.
2. The reference: Gymnasium's SyncVectorEnv in same-step autoreset over a
   one-fleet gymnasium.Env (below) that steps the C++ simulator itself, one
   episode after another, as `envsim run` records them. Gymnasium batches its
   infos, final_obs and final_info; tagenv's vector env must return exactly
   the same structures and values, step by step, across two episode ends.
3. Gymnasium's wrappers that read the autoreset mode work on it:
   RecordEpisodeStatistics (each episode's return and length), DictInfoToList,
   NormalizeReward; VectorObservationWrapper refuses same-step autoreset, as
   Gymnasium documents, and the check says so.
"""
import os
import sys
import warnings

farama = sys.argv[1]
for repo in ("Gymnasium", "Farama-Notifications"):
    sys.path.insert(0, os.path.join(farama, repo))

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402
from gymnasium.utils.env_checker import data_equivalence  # noqa: E402
from gymnasium.vector import AutoresetMode, SyncVectorEnv  # noqa: E402
from gymnasium.vector.utils import batch_space  # noqa: E402
from gymnasium.wrappers.vector import DictInfoToList, NormalizeReward, RecordEpisodeStatistics  # noqa: E402

import tagenv  # noqa: E402
from tagenv import _core  # noqa: E402

SETTINGS = {"episode.slots": 30, "failure.mode": "scheduled", "failure.uav": 2, "failure.slot": 12}
SEED = 4


class OneFleet(gymnasium.Env):
    """One environment of the vector env written as Gymnasium's single env:
    the whole fleet, episodes 0, 1, 2, ... of run SEED, each in its
    scheduled phase, with the vector env's documented info."""

    def __init__(self):
        self.config = _core.load_config("urban", "", tagenv.parallel.settings_list(SETTINGS))
        self.core = _core.Env(self.config)
        self.episode = -1
        vec = tagenv.vector_env(1, settings=SETTINGS)
        self.observation_space = vec.single_observation_space
        self.action_space = vec.single_action_space

    def info(self, metrics):
        return {"state": self.core.state(), "alive": self.core.alive().astype(bool),
                "metrics": np.array([float(metrics[c]) for c in tagenv.metric_names]),
                "episode_index": self.episode}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.episode += 1
        self.core.reset(_core.episode_seed(SEED, self.episode),
                        _core.phase_for_episode(self.episode, self.config))
        return self.core.observations(), self.info({c: 0.0 for c in tagenv.metric_names})

    def step(self, action):
        metrics = self.core.step(np.asarray(action, np.int32))
        info = self.info(metrics)
        if self.core.done:
            row = self.core.episode_metrics()
            row["episode"] = self.episode
            info["episode_metrics"] = row
        return self.core.observations(), float(metrics["reward"]), False, self.core.done, info


def main():
    print(f"gymnasium {gymnasium.__version__}")
    vec = tagenv.vector_env(1, settings=SETTINGS, seed=SEED)
    assert isinstance(vec, gymnasium.vector.VectorEnv), type(vec).__mro__
    assert isinstance(vec.single_observation_space, gymnasium.spaces.Box)
    assert isinstance(vec.single_action_space, gymnasium.spaces.MultiDiscrete)
    assert vec.observation_space == batch_space(vec.single_observation_space, 1)
    assert vec.action_space == batch_space(vec.single_action_space, 1)
    assert vec.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP

    ref = SyncVectorEnv([OneFleet], autoreset_mode=AutoresetMode.SAME_STEP)
    assert ref.single_observation_space == vec.single_observation_space
    got, want = vec.reset(), ref.reset()
    assert data_equivalence(got, want), (got[1].keys(), want[1].keys())
    rng = np.random.default_rng(0)
    ends = 0
    for step in range(75):  # two episode ends and part of a third episode
        actions = rng.integers(0, tagenv.num_actions, (1, vec.num_agents))
        got, want = vec.step(actions), ref.step(actions)
        if not data_equivalence(got, want):
            for name, g, w in zip(("obs", "reward", "terminated", "truncated", "info"), got, want):
                if not data_equivalence(g, w):
                    print(f"step {step}: {name} differs:\n tagenv    {g}\n gymnasium {w}")
            sys.exit(1)
        ends += int(got[3][0])
    assert ends == 2, ends
    print("equal to Gymnasium's SyncVectorEnv (same-step autoreset) over 75 steps, 2 episode ends")

    n = 3
    stats = RecordEpisodeStatistics(tagenv.vector_env(n, settings=SETTINGS, seed=SEED))
    listed = DictInfoToList(stats)
    listed.reset()
    total = np.zeros(n)
    for _ in range(30):
        _, reward, _, truncated, infos = listed.step(np.zeros((n, 4), np.int32))
        total += reward
    assert truncated.all() and isinstance(infos, list) and len(infos) == n
    for i in range(n):
        ep = infos[i]["final_info"]["episode_metrics"]
        assert infos[i]["final_info"]["episode_index"] == i
        assert np.isclose(stats.return_queue[i], total[i]) and stats.length_queue[i] == 30
        assert np.isclose(ep["reward"], total[i]), (ep["reward"], total[i])
        assert np.isclose(infos[i]["episode"]["r"], total[i]) and infos[i]["episode"]["l"] == 30
    print(f"DictInfoToList over RecordEpisodeStatistics: returns {np.round(total, 3).tolist()}, "
          "lengths 30, equal to the episodes' metrics.csv reward")

    norm = NormalizeReward(tagenv.vector_env(n, settings=SETTINGS, seed=SEED))
    norm.reset()
    for _ in range(31):
        norm.step(np.zeros((n, 4), np.int32))
    print("NormalizeReward: steps across an episode end")
    try:
        gymnasium.wrappers.vector.TransformObservation(vec, lambda o: o, vec.observation_space)
        print("TransformObservation accepted same-step autoreset: unexpected")
        sys.exit(1)
    except ValueError as e:
        print(f"TransformObservation refuses same-step autoreset, as documented: {e}")


if __name__ == "__main__":
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        main()
    for w in caught:
        print("warning:", w.message)
    sys.exit(1 if caught else 0)
