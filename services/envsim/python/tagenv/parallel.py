"""tagenv.parallel_env: the simulator under PettingZoo's Parallel API.

    env = tagenv.parallel_env(scenario="urban", settings={"failure.mode": "scheduled"})
    observations, infos = env.reset(seed=7)
    while env.agents:
        actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)

The dead-agent contract: a UAV that fails (a node failure of the paper) is
terminated in the step whose slot it failed after and leaves `agents`; it
never comes back within the episode.  Its last observation is all zeros.
When the last UAV fails, the rest of the episode (the GBS alone) is run at
once, so that the step which terminates it carries the episode's metrics,
the same T-slot episode as the vector env's and `envsim run`'s. An
action for a failed UAV, or for no UAV of the fleet, is a ValueError, as is a
missing action of a live one.  At the episode's end (T slots) every live UAV
is truncated.  Rewards are the team reward of the paper, the same for every
live UAV.  `state()` is the flat global state the critics use.

Seeds: reset(seed=S) starts run S at episode 0; reset() without a seed goes
on to the next episode of the same run; episode n of run S is the episode
`envsim run --seed S` records as episode n (EpisodeSeed(S, n)), in the phase
the paper's schedule gives episode n unless `phase` is fixed.
"""
import threading
import warnings

import numpy as np

from . import _core
from .render import render_map
from .spaces import Box, Discrete, observation_bounds

try:
    from pettingzoo import ParallelEnv as _Base
    PETTINGZOO = True
except ImportError:
    PETTINGZOO = False

    class _Base:
        """The attributes pettingzoo.ParallelEnv gives, for a machine without it."""
        metadata = {}
        possible_agents = []
        agents = []

        @property
        def num_agents(self):
            return len(self.agents)

        @property
        def max_num_agents(self):
            return len(self.possible_agents)

        @property
        def unwrapped(self):
            return self

        def render(self):
            return None

        def close(self):
            pass

        def __str__(self):
            return self.metadata.get("name", self.__class__.__name__)


def settings_list(settings):
    """{'failure.mode': 'none', 'uav.count': 8} -> ['failure.mode=none', 'uav.count=8']
    (the `--set` keys of the C++ commands; True/False as true/false)."""
    if settings is None:
        return []
    if not isinstance(settings, dict):
        raise ValueError("settings must be a dict of --set keys and values, e.g. {'failure.mode': 'none'}")
    out = []
    for key, value in settings.items():
        if isinstance(value, bool):
            value = "true" if value else "false"
        out.append(f"{key}={value}")
    return out


BUSY = ("another step() or reset() of this env is running in another thread: an env serves one "
        "thread at a time (give each thread an env of its own)")


class OneCall:
    """Holds an env for one step() or reset(); a second concurrent call is a
    RuntimeError naming the cause, never a hang or mixed-up data."""

    def __init__(self):
        self._lock = threading.Lock()

    def __enter__(self):
        if not self._lock.acquire(blocking=False):
            raise RuntimeError(BUSY)
        return self

    def __exit__(self, *exc):
        self._lock.release()
        return False


def check_seed(seed):
    """The run seed of reset(seed=...): None or a non-negative integer below
    2**63 (not a bool, not a float), else a ValueError naming it."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
    if not 0 <= int(seed) < 2**63:
        raise ValueError(f"seed must be a non-negative integer below 2**63, not {int(seed)}")
    return int(seed)


def check_options(options, known):
    """reset's options: None or a dict of known keys, else a ValueError naming them."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ValueError(f"options must be a dict, not {type(options).__name__}")
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; known: {sorted(known) or 'none'}")
    return options


def _action_value(agent, value):
    """The action as an int, or a ValueError naming the agent and the value."""
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"action of {agent} must be an integer in 0..{_core.num_actions - 1}, "
                         f"not {value!r}")
    if not 0 <= int(value) < _core.num_actions:
        raise ValueError(f"action {int(value)} of {agent} is not an action (0..{_core.num_actions - 1})")
    return int(value)


class TagParallelEnv(_Base):
    metadata = {"name": "tagenv_parallel_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, scenario="urban", config=None, settings=None, phase="schedule",
                 render_mode=None):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: None or 'rgb_array' (a picture of the "
                             "map; the live view is services/monitor)")
        if phase != "schedule" and phase not in _core.phases:
            raise ValueError(f"phase {phase!r}: one of schedule, {', '.join(_core.phases)}")
        self.render_mode = render_mode
        self.config = _core.load_config(scenario or "", config or "", settings_list(settings))
        if self.config.recover_after_slots > 0:
            raise ValueError("failure.recover_after_slots: under PettingZoo's API a terminated agent "
                             "never returns; use tagenv.vector_env, whose alive masks show a UAV back")
        self.phase = phase
        self._core = _core.Env(self.config)
        self._one_call = OneCall()
        k = self.config.num_agents
        self.possible_agents = [f"uav_{i}" for i in range(k)]
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents = []
        low, high = observation_bounds(self.config)
        self._observation_spaces = {a: Box(low, high, dtype=np.float32) for a in self.possible_agents}
        self._action_spaces = {a: Discrete(_core.num_actions) for a in self.possible_agents}
        self.state_space = Box(-1.0, 1.0, shape=(self.config.state_dim,), dtype=np.float32)
        self.run_seed = None
        self.episode = -1
        self._actions = np.zeros(k, np.int64)

    # --- spaces: the same object on every call (PettingZoo asks it) ---
    def observation_space(self, agent):
        return self._observation_spaces[agent]

    def action_space(self, agent):
        return self._action_spaces[agent]

    @property
    def observation_spaces(self):
        """{agent: its observation space} (PettingZoo's attribute), the same objects."""
        return dict(self._observation_spaces)

    @property
    def action_spaces(self):
        """{agent: its action space} (PettingZoo's attribute), the same objects."""
        return dict(self._action_spaces)

    @property
    def core(self):
        """The C++ environment (tagenv._core.Env): for the built-in controllers."""
        return self._core

    def reset(self, seed=None, options=None):
        with self._one_call:
            return self._reset(seed, options)

    def _reset(self, seed, options):
        # Every input checked before anything changes: a refused call leaves the env as it was.
        seed = check_seed(seed)
        options = check_options(options, ("phase",))
        phase = options.get("phase", self.phase)
        if phase != "schedule" and phase not in _core.phases:
            raise ValueError(f"phase {phase!r}: one of schedule, {', '.join(_core.phases)}")
        if seed is not None:
            run_seed, episode = seed, 0
        elif self.run_seed is None:
            run_seed, episode = int(np.random.SeedSequence().entropy % 2**63), 0
        else:
            run_seed, episode = self.run_seed, self.episode + 1
        if phase == "schedule":
            phase = _core.phase_for_episode(episode, self.config)
        self._core.reset(_core.episode_seed(run_seed, episode), phase)
        self.run_seed, self.episode, self.current_phase = run_seed, episode, phase
        alive = self._core.alive()
        self.agents = [a for a in self.possible_agents if alive[self._index[a]]]
        obs = self._core.observations()
        observations = {a: obs[self._index[a]] for a in self.agents}
        infos = {a: {"episode": self.episode, "phase": phase} for a in self.agents}
        return observations, infos

    def step(self, actions):
        with self._one_call:
            return self._step(actions)

    def _step(self, actions):
        if not self.agents:
            raise ValueError("step() after the episode ended (every UAV terminated or truncated): "
                             "call reset()")
        live = set(self.agents)
        for agent in actions:
            if agent not in live:
                if agent in self._index:
                    raise ValueError(f"{agent} has failed and takes no action (it left env.agents)")
                raise ValueError(f"{agent!r} is not an agent of this fleet ({self.possible_agents[0]}.."
                                 f"{self.possible_agents[-1]})")
        self._actions[:] = _core.hover_action
        for agent in self.agents:
            if agent not in actions:
                raise ValueError(f"no action for {agent}: every live agent acts every slot")
            self._actions[self._index[agent]] = _action_value(agent, actions[agent])
        metrics = self._core.step(self._actions)
        done = self._core.done
        alive = self._core.alive()
        obs = self._core.observations()
        acting = self.agents
        reward = float(metrics["reward"])
        observations = {a: obs[self._index[a]] for a in acting}
        rewards = {a: reward for a in acting}
        terminations = {a: not bool(alive[self._index[a]]) for a in acting}
        truncations = {a: bool(done and alive[self._index[a]]) for a in acting}
        if not done and all(terminations.values()):
            # The last UAV failed: no agent is left to act, but the episode
            # is the simulator's T slots (the GBS serves on), as `envsim run`
            # and the vector env record it. Run it out, so its metrics come
            # with this last step.
            while not self._core.done:
                self._core.step(self._actions)
            done = True
        episode = self._core.episode_metrics() if done else None
        if episode is not None:
            episode.update(episode=self.episode, phase=self.current_phase)
        infos = {}
        for a in acting:
            info = dict(metrics)
            if episode is not None:
                info["episode_metrics"] = dict(episode)
            infos[a] = info
        self.agents = [a for a in acting if not terminations[a] and not truncations[a]]
        return observations, rewards, terminations, truncations, infos

    def state(self):
        return self._core.state()

    def render(self):
        """With render_mode="rgb_array": the map now as a [400, 400, 3] uint8
        array (tagenv/render.py says what it shows); None otherwise."""
        if self.render_mode is None:
            warnings.warn("render() of an env made without render_mode: pass "
                          "render_mode='rgb_array' to parallel_env", stacklevel=2)
            return None
        with self._one_call:
            return render_map(self._core.map())

    def close(self):
        pass


def parallel_env(scenario="urban", config=None, settings=None, **kwargs):
    """A TagParallelEnv: `scenario` a preset (urban, suburban, rural), `config`
    a YAML file over it, `settings` the `--set` keys as a dict; keyword
    `phase` fixes the mobility phase (default: the paper's schedule)."""
    return TagParallelEnv(scenario=scenario, config=config, settings=settings, **kwargs)


raw_env = parallel_env
