"""Load-torque disturbances ``tau_load(t)`` (Eq. 4), joint side [N m].

Each factory returns a function of time giving an ``(n,)`` array; add them with :func:`combine`.
A positive load needs a positive motor torque to hold (it enters Eq. 4 with ``+``).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..errors import ConfigError

Load = Callable[[float], np.ndarray]


def _vec(value, n):
    v = np.asarray(value, dtype=float)
    return np.broadcast_to(v, (n,)).copy() if v.ndim == 0 else v.reshape(n)


def step(t0: float, torque, n: int = 6) -> Load:
    """A load that switches on at ``t0`` [s] and stays: ``torque`` [N m], scalar or ``(n,)``."""
    tau = _vec(torque, n)
    zero = np.zeros(n)
    return lambda t: tau if t >= t0 else zero


def pulse(t0: float, width: float, torque, n: int = 6) -> Load:
    """A rectangular load pulse from ``t0`` for ``width`` seconds."""
    if width <= 0:
        raise ConfigError("disturbance", "width", width, "a pulse width > 0 s")
    tau = _vec(torque, n)
    zero = np.zeros(n)
    return lambda t: tau if t0 <= t < t0 + width else zero


def sine(amplitude, frequency: float, n: int = 6, t0: float = 0.0) -> Load:
    """A sinusoidal load ``amplitude sin(2 pi f (t - t0))`` from ``t0`` on."""
    amp = _vec(amplitude, n)
    zero = np.zeros(n)
    return lambda t: amp * np.sin(2 * np.pi * frequency * (t - t0)) if t >= t0 else zero


def combine(*loads: Load) -> Load:
    """The sum of several loads."""
    return lambda t: sum(f(t) for f in loads)
