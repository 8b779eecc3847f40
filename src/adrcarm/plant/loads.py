"""Load-torque disturbances ``tau_load(t)`` (Eq. 4), joint side [N m].

Each factory returns a load: called with a time it gives an ``(n,)`` array, and its ``table``
gives the rows of many times at once (what a run's load table needs, without a Python call per
tick); add loads with :func:`combine`. A positive load needs a positive motor torque to hold (it
enters Eq. 4 with ``+``).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..errors import ConfigError

Load = Callable[[float], np.ndarray]


def _vec(value, n):
    v = np.asarray(value, dtype=float)
    return np.broadcast_to(v, (n,)).copy() if v.ndim == 0 else v.reshape(n)


class _Switched:
    """``torque`` while ``on(t)``, zero otherwise."""

    def __init__(self, tau):
        self.tau = tau
        self.zero = np.zeros_like(tau)

    def __call__(self, t):
        return self.tau if self.on(t) else self.zero

    def table(self, times) -> np.ndarray:
        """``(N, n)``: the load at each of ``times`` (the same values as calls, row by row)."""
        t = np.asarray(times, dtype=float)
        return np.where(self.on(t)[:, None], self.tau, 0.0)


class _Step(_Switched):
    def __init__(self, t0, tau):
        super().__init__(tau)
        self.t0 = t0

    def on(self, t):
        return t >= self.t0


class _Pulse(_Switched):
    def __init__(self, t0, width, tau):
        super().__init__(tau)
        self.t0, self.width = t0, width

    def on(self, t):
        return (self.t0 <= t) & (t < self.t0 + self.width)


def step(t0: float, torque, n: int = 6) -> Load:
    """A load that switches on at ``t0`` [s] and stays: ``torque`` [N m], scalar or ``(n,)``."""
    return _Step(t0, _vec(torque, n))


def pulse(t0: float, width: float, torque, n: int = 6) -> Load:
    """A rectangular load pulse from ``t0`` for ``width`` seconds."""
    if width <= 0:
        raise ConfigError("disturbance", "width", width, "a pulse width > 0 s")
    return _Pulse(t0, width, _vec(torque, n))


def sine(amplitude, frequency: float, n: int = 6, t0: float = 0.0) -> Load:
    """A sinusoidal load ``amplitude sin(2 pi f (t - t0))`` from ``t0`` on (no ``table``: a
    vectorised sine may differ from the scalar one in the last bit, so tables call it per tick)."""
    amp = _vec(amplitude, n)
    zero = np.zeros(n)
    return lambda t: amp * np.sin(2 * np.pi * frequency * (t - t0)) if t >= t0 else zero


class _Sum:
    def __init__(self, loads):
        self.loads = loads

    def __call__(self, t):
        return sum(f(t) for f in self.loads)


def combine(*loads: Load) -> Load:
    """The sum of several loads (with a ``table`` when each of them has one)."""
    out = _Sum(loads)
    if all(hasattr(f, "table") for f in loads):
        out.table = lambda times: sum(f.table(times) for f in loads)
    return out
