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
info["episode"] int64 [N] (the episode each env runs).  One env serves one
thread at a time: a step() or reset() while another runs is a RuntimeError.

Same-step reset: all episodes last T slots, so the batch ends together; the
step that ends it returns the next batch's first observations, truncated all
true, and info["final_observation"], info["final_state"] and
info["episode_metrics"] (the ended episodes' metrics.csv rows).  Batch b runs
episodes b*N .. b*N+N-1 of run `seed`, env i episode b*N+i, each in its own
phase of the schedule: exactly the episodes `envsim run --seed` records,
whatever num_threads.
"""
import numpy as np

from . import _core
from .parallel import OneCall, check_options, check_seed, settings_list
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
        self._one_call = OneCall()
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
        with self._one_call:
            seed = check_seed(seed)  # checked before anything changes
            check_options(options, ())
            if seed is not None and seed != self.seed:
                threads = self._batch.num_threads
                batch = _core.BatchedEnv(self.config, self.num_envs, seed, threads, self.phase)
                self._batch, self.seed = batch, seed
            self._batch.reset()
            obs, _, info = self._split(self._batch.arrays())
            return obs, info

    def step(self, actions):
        with self._one_call:
            return self._step(self._checked(actions))

    def _checked(self, actions):
        """[N, K] int32 actions, or a ValueError naming what is wrong: an
        integer array of that shape, every value in 0..10 before any cast
        (2**32 + 3 is no action 3)."""
        actions = np.asarray(actions)
        if actions.dtype.kind not in "iu":
            raise ValueError(f"actions must be integers, not {actions.dtype}")
        want = (self.num_envs, self.num_agents)
        if actions.shape != want:
            raise ValueError(f"actions must be an {list(want)} integer array, not shape {list(actions.shape)}")
        if actions.dtype == np.int32:
            return actions  # the C++ batch checks each value of its own dtype, naming the first bad one
        # Another integer dtype would wrap in the cast to int32: its values are checked
        # first, in one pass (as unsigned, a negative value is beyond every action).
        if (actions.astype(np.uint64, copy=False) >= _core.num_actions).any():
            i, k = np.argwhere((actions < 0) | (actions >= _core.num_actions))[0]
            raise ValueError(f"actions[{i}, {k}] = {actions[i, k]} is not an action "
                             f"(0..{_core.num_actions - 1})")
        return actions.astype(np.int32)

    def _step(self, actions):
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
