"""A minimal joint PD controller: the benchmark's load and the simulator tests' probe."""

from __future__ import annotations

import numpy as np

from ..tick import TICK
from .controller import Task


class JointPD:
    """Motor-side PD on the encoder with a backward-difference velocity, one task at ``period``.

    ``i_cmd = (kp (eta q_ref - y) - kd v_y) / (eta k_m) * eta k_m``-style gains are given directly in
    A per motor rad (``kp``) and A per motor rad/s (``kd``); ``i_bias`` [A] is added (e.g. gravity).
    """

    def __init__(self, reference, eta, kp, kd, period: float = TICK, i_bias=0.0, name: str = "pd"):
        self.n = reference.n
        self.ref_motor = reference.q * np.asarray(eta)
        self.kp = np.broadcast_to(np.asarray(kp, float), (self.n,))
        self.kd = np.broadcast_to(np.asarray(kd, float), (self.n,))
        self.period = period
        self.i_bias = np.broadcast_to(np.asarray(i_bias, float), (self.n,))
        self.name = name
        self._u = np.zeros(self.n)
        self._y_prev = np.zeros(self.n)
        self._v = np.zeros(self.n)

    def tasks(self):
        return [Task(self.name, self.period, self._update)]

    def reset(self, y_motor0):
        self._y_prev = np.array(y_motor0, float)
        self._v[:] = 0.0
        self._u[:] = self.i_bias

    def _update(self, k, t, y):
        kr = min(k, len(self.ref_motor) - 1)
        self._v = (y - self._y_prev) / self.period
        self._y_prev = y
        self._u = self.kp * (self.ref_motor[kr] - y) - self.kd * self._v + self.i_bias

    @property
    def command(self):
        return self._u

    def probes(self):
        return {}
