"""tagenv.vector_env: N environments stepped in C++, a Gymnasium vector env.

    vec = tagenv.vector_env(8, scenario="urban", seed=1, num_threads=2)
    obs, info = vec.reset()                       # obs [N, K, obs_dim]
    obs, reward, terminated, truncated, info = vec.step(actions)   # actions [N, K]

Gymnasium 1.x's VectorEnv API (a `gymnasium.vector.VectorEnv` where
Gymnasium is importable): one environment is the whole fleet, so
single_observation_space is a Box (K, obs_dim) and single_action_space a
MultiDiscrete([11] * K); observation_space and action_space are their
batches (N, K, obs_dim) and (N, K).  Arrays, never per-agent objects:
reward float64 [N] (the team reward); terminated bool [N], always false (an
episode never ends early: with every UAV failed the GBS serves on);
truncated bool [N] (the episode reached T slots); info["state"] float32
[N, state_dim], info["alive"] bool [N, K] (a failed UAV is false: stays so
to the episode's end, or until it comes back when
failure.recover_after_slots is set), info["metrics"] float64
[N, len(metric_names)] (this slot's, columns tagenv.metric_names),
info["episode_index"] int64 [N] (the episode each env runs); each key with
its Gymnasium mask ("_state", ...).  One env serves one thread at a time: a
step() or reset() while another runs is a RuntimeError.

Same-step autoreset (metadata["autoreset_mode"] is AutoresetMode.SAME_STEP):
all episodes last T slots, so the batch ends together; the step that ends it
returns the next batch's first observations and info, as reset() would, with
truncated all true, info["final_obs"] (an object array of the N ended
episodes' last observations [K, obs_dim]) and info["final_info"] (the ended
episodes' last info: state, alive, metrics, episode_index, and
episode_metrics, their metrics.csv rows, one array [N] per column), each
with its mask.  Batch b runs episodes b*N .. b*N+N-1 of run `seed`, env i
episode b*N+i, each in its own phase of the schedule: exactly the episodes
`envsim run --seed` records, whatever num_threads.
"""
import numpy as np

from . import _core
from .parallel import OneCall, check_options, check_seed, settings_list
from .spaces import Box, MultiDiscrete, batch_space, observation_bounds

try:
    from gymnasium.vector import AutoresetMode, VectorEnv as _Base
    GYMNASIUM_VECTOR = True
except ImportError:
    import enum

    GYMNASIUM_VECTOR = False

    class AutoresetMode(enum.Enum):
        """Gymnasium's names and values, for a machine without it."""
        NEXT_STEP = "NextStep"
        SAME_STEP = "SameStep"
        DISABLED = "Disabled"

    class _Base:
        """The attributes gymnasium.vector.VectorEnv gives, for a machine without it."""
        metadata = {}
        spec = None
        render_mode = None
        closed = False

        def render(self):
            return None

        def close(self, **kwargs):
            if not self.closed:
                self.close_extras(**kwargs)
            self.closed = True

        def close_extras(self, **kwargs):
            pass

        @property
        def unwrapped(self):
            return self

        def __repr__(self):
            return f"{self.__class__.__name__}(num_envs={self.num_envs})"


def _with_masks(info, n):
    """Gymnasium's vector info: every key paired with its mask `_key`, here
    all true (every env has every key). The masks are rows of one array
    (one allocation a step; each row its own memory)."""
    masks = np.ones((len(info), n), dtype=bool)
    out = {}
    for row, (key, value) in enumerate(info.items()):
        out[key] = _with_masks(value, n) if isinstance(value, dict) else value
        out[f"_{key}"] = masks[row]
    return out


class TagVectorEnv(_Base):
    metadata = {"name": "tagenv_vector_v0", "autoreset_mode": AutoresetMode.SAME_STEP,
                "render_modes": []}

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
        k = self.num_agents
        self.single_observation_space = Box(np.tile(low, (k, 1)), np.tile(high, (k, 1)),
                                            dtype=np.float32)
        self.single_action_space = MultiDiscrete(np.full(k, _core.num_actions), dtype=np.int64)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.single_state_space = Box(-1.0, 1.0, shape=(self.state_dim,), dtype=np.float32)

    @property
    def num_threads(self):
        return self._open().num_threads

    def _open(self):
        if self._batch is None:
            raise RuntimeError("this TagVectorEnv is closed")
        return self._batch

    def _info(self, arrays):
        obs, rewards, alive, states, metrics, episodes = arrays
        info = {"state": states, "alive": alive, "metrics": metrics, "episode_index": episodes}
        return obs, rewards, info

    def reset(self, *, seed=None, options=None):
        """Back to batch 0 of run `seed` (default: the seed given at construction)."""
        with self._one_call:
            batch = self._open()
            seed = check_seed(seed)  # checked before anything changes
            check_options(options, ())
            if seed is not None and seed != self.seed:
                batch = _core.BatchedEnv(self.config, self.num_envs, seed, batch.num_threads,
                                         self.phase)
                self._batch, self.seed = batch, seed
            batch.reset()
            obs, _, info = self._info(batch.arrays())
            return obs, _with_masks(info, self.num_envs)

    def step(self, actions):
        with self._one_call:
            batch = self._open()
            return self._step(batch, self._checked(actions))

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

    def _step(self, batch, actions):
        obs, rewards, info = self._info(batch.step(actions))
        n = self.num_envs
        ended = batch.batch_ended
        if ended:
            rows = batch.finished_episodes()
            final_info = {"state": batch.final_states(), "alive": batch.final_alive(),
                          "metrics": batch.final_metrics(),
                          "episode_index": np.array([r["episode"] for r in rows], dtype=np.int64),
                          "episode_metrics": {c: np.array([r[c] for r in rows]) for c in rows[0]}}
            final_obs = np.empty(n, dtype=object)
            for i, o in enumerate(batch.final_observations()):
                final_obs[i] = o
            info["final_obs"], info["final_info"] = final_obs, final_info
        return (obs, rewards, np.zeros(n, dtype=bool), np.full(n, ended), _with_masks(info, n))

    def close_extras(self, **kwargs):
        self._batch = None


def vector_env(num_envs, scenario="urban", config=None, settings=None, seed=0, num_threads=1, **kwargs):
    """A TagVectorEnv of `num_envs` environments (see the module's docstring)."""
    return TagVectorEnv(num_envs, scenario=scenario, config=config, settings=settings, seed=seed,
                        num_threads=num_threads, **kwargs)
