"""tagenv.vector_env: N environments stepped in C++, in EnvPool's shape.

    vec = tagenv.vector_env(8, scenario="urban", seed=1, num_threads=2)
    obs, info = vec.reset()                       # obs [N, K, obs_dim]
    obs, reward, terminated, truncated, info = vec.step(actions)   # actions [N, K]

Arrays, never per-agent objects: obs float32 [N, K, obs_dim]; reward float64
[N] (the team reward); terminated bool [N, K] (the UAV has failed: stays true
to the episode's end, or until it comes back when failure.recover_after_slots
is set); truncated bool [N] (the episode reached T slots);
info["state"] float32 [N, state_dim], info["alive"] bool [N, K],
info["metrics"] float64 [N, len(metric_names)] (columns: tagenv.metric_names),
info["episode"] int64 [N] (the episode each env runs).

Same-step reset: all episodes last T slots, so the batch ends together; the
step that ends it returns the next batch's first observations, truncated all
true, and info["final_observation"], info["final_state"] and
info["episode_metrics"] (the ended episodes' metrics.csv rows).  Batch b runs
episodes b*N .. b*N+N-1 of run `seed`, env i episode b*N+i, exactly the
episodes `envsim run --seed` records, whatever num_threads.
"""
import numpy as np

from . import _core
from .parallel import settings_list
from .spaces import Box, Discrete, observation_bounds


class TagVectorEnv:
    metadata = {"name": "tagenv_vector_v0"}

    def __init__(self, num_envs, scenario="urban", config=None, settings=None, seed=0,
                 num_threads=1, phase="schedule"):
        if phase != "schedule" and phase not in _core.phases:
            raise ValueError(f"phase {phase!r}: one of schedule, {', '.join(_core.phases)}")
        self.config = _core.load_config(scenario or "", config or "", settings_list(settings))
        self.num_envs = int(num_envs)
        self.seed = int(seed)
        self.phase = phase
        self._batch = _core.BatchedEnv(self.config, self.num_envs, self.seed, int(num_threads), phase)
        self.num_agents = self.config.num_agents
        self.obs_dim = self.config.obs_dim
        self.state_dim = self.config.state_dim
        self.metric_names = list(_core.metric_names)
        low, high = observation_bounds(self.config)
        self.single_observation_space = Box(low, high, dtype=np.float32)
        self.single_action_space = Discrete(_core.num_actions)
        self.state_space = Box(-1.0, 1.0, shape=(self.state_dim,), dtype=np.float32)

    @property
    def num_threads(self):
        return self._batch.num_threads

    @staticmethod
    def _split(arrays):
        obs, rewards, alive, states, metrics, episodes = arrays
        return obs, rewards, {"state": states, "alive": alive, "metrics": metrics, "episode": episodes}

    def reset(self, seed=None, options=None):
        """Back to batch 0 of run `seed` (default: the seed given at construction)."""
        if seed is not None and int(seed) != self.seed:
            threads = self._batch.num_threads
            self.seed = int(seed)
            self._batch = _core.BatchedEnv(self.config, self.num_envs, self.seed, threads, self.phase)
        self._batch.reset()
        obs, _, info = self._split(self._batch.arrays())
        return obs, info

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.dtype.kind not in "iu":
            raise ValueError(f"actions must be integers, not {actions.dtype}")
        obs, rewards, info = self._split(self._batch.step(actions))
        ended = self._batch.batch_ended
        if ended:
            info["final_observation"] = self._batch.final_observations()
            info["final_state"] = self._batch.final_states()
            info["episode_metrics"] = self._batch.finished_episodes()
            terminated = ~self._batch.final_alive()  # who had failed by the ended episodes' end
        else:
            terminated = ~info["alive"]
        return obs, rewards, terminated, np.full(self.num_envs, ended), info

    def close(self):
        self._batch = None


def vector_env(num_envs, scenario="urban", config=None, settings=None, seed=0, num_threads=1, **kwargs):
    """A TagVectorEnv of `num_envs` environments (see the module's docstring)."""
    return TagVectorEnv(num_envs, scenario=scenario, config=config, settings=settings, seed=seed,
                        num_threads=num_threads, **kwargs)
