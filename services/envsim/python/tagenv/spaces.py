"""The spaces of tagenv: Gymnasium's when it is importable, else small classes
with the same interface (shape, dtype, n, contains, sample(mask=None), seed),
so tagenv works on a machine without Gymnasium and plugs into PettingZoo,
which needs Gymnasium, where it is installed."""
import numpy as np

try:
    from gymnasium.spaces import Box, Discrete, MultiDiscrete  # noqa: F401
    GYMNASIUM = True
except ImportError:
    GYMNASIUM = False

    class _Space:
        def __init__(self, shape, dtype, seed=None):
            self.shape = tuple(shape)
            self.dtype = np.dtype(dtype)
            self._np_random = None
            if seed is not None:
                self.seed(seed)

        @property
        def np_random(self):
            if self._np_random is None:
                self.seed()
            return self._np_random

        def seed(self, seed=None):
            """Seeds sample(); returns the seed used, as Gymnasium does."""
            seq = np.random.SeedSequence(seed)
            self._np_random = np.random.Generator(np.random.PCG64(seq))
            return [seq.entropy]

        def __contains__(self, x):
            return self.contains(x)

    class Box(_Space):
        """Boxes of R^n: low <= x <= high element-wise."""

        def __init__(self, low, high, shape=None, dtype=np.float32, seed=None):
            shape = np.shape(low) if shape is None else shape
            super().__init__(shape, dtype, seed)
            self.low = np.broadcast_to(np.asarray(low, dtype), self.shape).copy()
            self.high = np.broadcast_to(np.asarray(high, dtype), self.shape).copy()

        def contains(self, x):
            if not isinstance(x, np.ndarray):
                try:
                    x = np.asarray(x, dtype=self.dtype)
                except (ValueError, TypeError):
                    return False
            return bool(x.shape == self.shape and np.can_cast(x.dtype, self.dtype)
                        and np.all(x >= self.low) and np.all(x <= self.high))

        def sample(self, mask=None):
            if mask is not None:
                raise ValueError("Box.sample takes no mask")
            if np.issubdtype(self.dtype, np.integer):  # every integer of [low, high], as Gymnasium
                return self.np_random.integers(self.low, self.high.astype(np.int64) + 1).astype(self.dtype)
            # Uniform where both bounds are finite, as Gymnasium samples them.
            return self.np_random.uniform(self.low, self.high).astype(self.dtype)

        def __repr__(self):
            return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"

        def __eq__(self, other):
            return (isinstance(other, Box) and self.shape == other.shape
                    and np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high))

    class Discrete(_Space):
        """{0, 1, ..., n - 1}."""

        def __init__(self, n, seed=None):
            super().__init__((), np.int64, seed)
            self.n = np.int64(n)
            self.start = np.int64(0)

        def contains(self, x):
            if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
                return 0 <= int(x) < self.n
            if isinstance(x, np.ndarray) and x.shape == () and np.issubdtype(x.dtype, np.integer):
                return 0 <= int(x) < self.n
            return False

        def sample(self, mask=None):
            if mask is None:
                return np.int64(self.np_random.integers(self.n))
            mask = np.asarray(mask)
            if mask.shape != (self.n,) or mask.dtype != np.int8:
                raise ValueError(f"the mask must be an int8 array of shape ({self.n},)")
            allowed = np.flatnonzero(mask)
            if allowed.size == 0:
                return np.int64(0)
            return np.int64(self.np_random.choice(allowed))

        def __repr__(self):
            return f"Discrete({self.n})"

        def __eq__(self, other):
            return isinstance(other, Discrete) and self.n == other.n

    class MultiDiscrete(_Space):
        """Arrays x of nvec's shape with 0 <= x < nvec element-wise."""

        def __init__(self, nvec, dtype=np.int64, seed=None):
            self.nvec = np.asarray(nvec, dtype=dtype)
            super().__init__(self.nvec.shape, dtype, seed)
            self.start = np.zeros_like(self.nvec)

        def contains(self, x):
            if not isinstance(x, np.ndarray):
                try:
                    x = np.asarray(x)
                except (ValueError, TypeError):
                    return False
            return bool(x.shape == self.shape and x.dtype.kind in "iu"
                        and np.all(x >= 0) and np.all(x < self.nvec))

        def sample(self, mask=None):
            if mask is not None:
                raise ValueError("this MultiDiscrete.sample takes no mask")
            return self.np_random.integers(self.nvec).astype(self.dtype)

        def __repr__(self):
            return f"MultiDiscrete({self.nvec})"

        def __eq__(self, other):
            return isinstance(other, MultiDiscrete) and np.array_equal(self.nvec, other.nvec)


def observation_bounds(config):
    """(low, high) of a local observation (spec "Local observation"; layout in
    common/agent_interface.h), from the configuration's sizes: altitude share
    in [0, 1]; velocities / V_max in [-1, 1] (the kinematics cap the speed);
    offsets / 1000 m within the area's side or the highest altitude, whichever
    is larger; presence flags, user-count shares and the served share in
    [0, 1]."""
    from . import _core
    k = config.num_agents
    lay = _core.observation_layout(k)
    reach = max(config.area_size_m, config.max_altitude_m) / 1000.0
    low = np.zeros(lay["size"], np.float32)
    high = np.ones(lay["size"], np.float32)
    s = lay["self"]
    low[s + 1:s + 4] = -1.0                      # v / V_max
    g = lay["gbs"]
    low[g:g + 3], high[g:g + 3] = -reach, reach  # GBS anchor
    for slot in range(k - 1):
        o = lay["neighbours"] + slot * lay["neighbour_size"]
        low[o:o + 3], high[o:o + 3] = -reach, reach  # dp
        low[o + 3:o + 6] = -1.0                      # v / V_max; o + 6: present
    srv = lay["served"]
    low[srv + 1:srv + 3], high[srv + 1:srv + 3] = -reach, reach  # centroid offset
    return low, high


def batch_space(space, n):
    """The space of n stacked samples of `space`: Gymnasium's batch_space
    where it is importable, else the same result for the two kinds tagenv
    batches (a Box tiled along a new first axis; a MultiDiscrete becomes an
    integer Box of 0..nvec - 1, as Gymnasium makes it)."""
    if GYMNASIUM:
        from gymnasium.vector.utils import batch_space as gym_batch_space
        return gym_batch_space(space, n)
    if isinstance(space, MultiDiscrete):
        high = np.tile(space.nvec - 1, (n,) + (1,) * space.nvec.ndim)
        return Box(np.zeros_like(high), high, dtype=space.dtype)
    if isinstance(space, Box):
        reps = (n,) + (1,) * len(space.shape)
        return Box(np.tile(space.low, reps), np.tile(space.high, reps), dtype=space.dtype)
    raise TypeError(f"batch_space: {type(space).__name__} is not a space tagenv batches")
