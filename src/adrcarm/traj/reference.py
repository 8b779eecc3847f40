"""Joint references: what a controller tracks, sampled at the simulator tick."""

from __future__ import annotations

from dataclasses import dataclass, field

import math

import numpy as np


def _finite(x) -> bool:
    """``math.isfinite`` that is False (not an exception) for what is no real number: text,
    None, or an integer too large for a float."""
    try:
        return math.isfinite(x)
    except (TypeError, ValueError, OverflowError):
        return False


@dataclass(frozen=True)
class JointReference:
    """Joint-side reference sampled uniformly at the simulator tick.

    Attributes
    ----------
    t : (N,) s, uniform, ``t[0] = 0``.
    q, qd, qdd : (N, n) joint rad, rad/s, rad/s^2, mutually consistent.
    x : (N, 3) tool position reference in m (None for pure joint references).
    R : (N, 3, 3) tool orientation reference (None for pure joint references).
    info : dict, optional facts about how the reference was built (e.g. by
        :func:`adrcarm.traj.joint.joint_reference`: number of IK knots, largest condition
        number); not used by controllers.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    x: np.ndarray | None = None
    R: np.ndarray | None = None
    info: dict | None = field(default=None, compare=False)

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def n(self) -> int:
        return self.q.shape[1]

    def __len__(self) -> int:
        return len(self.t)

    @classmethod
    def hold(cls, q: np.ndarray, duration: float, dt: float) -> "JointReference":
        """A reference that holds the joint position ``q`` for ``duration`` seconds."""
        from ..errors import ConfigError
        from .trajectory import MAX_SAMPLES

        q = np.asarray(q, dtype=float)
        if q.ndim != 1 or not np.all(np.isfinite(q)):
            raise ConfigError(None, "q", q.tolist(), "a finite joint vector (n,) in rad")
        for name, v in (("duration", duration), ("dt", dt)):
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) \
                    or not _finite(v) or v < 0 or (name == "dt" and v == 0):
                raise ConfigError(None, name, v, f"a finite {name} >= 0 in s" if name ==
                                  "duration" else "a positive sampling period in s")
        if duration / dt > MAX_SAMPLES:
            raise ConfigError(None, "duration", duration, f"at most MAX_SAMPLES x dt = "
                              f"{MAX_SAMPLES * dt:g} s ({MAX_SAMPLES:.0e} samples)")
        N = int(round(duration / dt)) + 1
        t = np.arange(N) * dt
        Q = np.tile(q, (N, 1))
        return cls(t=t, q=Q, qd=np.zeros_like(Q), qdd=np.zeros_like(Q))
