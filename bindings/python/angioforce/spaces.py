"""Spaces for angioforce.env: gymnasium's when it is importable, else small stand-ins with the
same attributes and methods used by common RL code (shape, dtype, low, high, sample, contains,
seed)."""

import numpy as np

try:  # pragma: no cover - depends on the machine
    import gymnasium as _gym

    HAVE_GYMNASIUM = True
except ImportError:  # the stand-ins below
    _gym = None
    HAVE_GYMNASIUM = False


class _Box:
    """A box in R^n: low <= x <= high elementwise (bounds may be infinite)."""

    def __init__(self, low, high, shape=None, dtype=np.float64, seed=None):
        self.dtype = np.dtype(dtype)
        if shape is None:
            shape = np.shape(low)
        self.shape = tuple(shape)
        self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), self.shape).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), self.shape).copy()
        if np.any(self.low > self.high):
            raise ValueError("Box: low > high")
        self._np_random = None
        if seed is not None:
            self.seed(seed)

    @property
    def np_random(self):
        if self._np_random is None:
            self.seed()
        return self._np_random

    def seed(self, seed=None):
        self._np_random = np.random.default_rng(seed)
        return [seed]

    def sample(self):
        # finite bounds: uniform; half-infinite: exponential from the finite side; none: normal
        low, high = self.low, self.high
        rng = self.np_random
        x = np.empty(self.shape, dtype=np.float64)
        lo_f, hi_f = np.isfinite(low), np.isfinite(high)
        both = lo_f & hi_f
        x[both] = rng.uniform(low[both], high[both])
        only_lo = lo_f & ~hi_f
        x[only_lo] = low[only_lo] + rng.exponential(size=int(only_lo.sum()))
        only_hi = ~lo_f & hi_f
        x[only_hi] = high[only_hi] - rng.exponential(size=int(only_hi.sum()))
        neither = ~lo_f & ~hi_f
        x[neither] = rng.normal(size=int(neither.sum()))
        return x.astype(self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return bool(
            x.shape == self.shape
            and np.can_cast(x.dtype, self.dtype, casting="same_kind")
            and np.all(x >= self.low)
            and np.all(x <= self.high)
        )

    __contains__ = contains

    def __repr__(self):
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"

    def __eq__(self, other):
        return (
            isinstance(other, _Box)
            and self.shape == other.shape
            and np.array_equal(self.low, other.low)
            and np.array_equal(self.high, other.high)
        )


def Box(low, high, shape=None, dtype=np.float64, seed=None):
    """gymnasium.spaces.Box when gymnasium is importable, else the stand-in."""
    if HAVE_GYMNASIUM:
        return _gym.spaces.Box(low=low, high=high, shape=shape, dtype=dtype, seed=seed)
    return _Box(low, high, shape=shape, dtype=dtype, seed=seed)
