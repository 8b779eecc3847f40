"""The friction law of :class:`adrcarm.robot.Friction`, compiled, for joint and motor together.

One stacked evaluation gives the joint friction and the motor friction carried to the joint side
(``eta F_m(eta v)``) with their derivatives: the robot's ``friction`` / ``friction_derivative``
and the plant's substep kernels all call it, so there is one compiled copy of the law beside the
readable NumPy one in ``Friction.torque`` (tested equal).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def stribeck(v, Fc, ds, inv_vs, inv_eps, Fv):
    """Friction ``[Fc + ds exp(-(v/vs)^2)] tanh(v/eps) + Fv v`` and its derivative in ``v``."""
    x = v * inv_vs
    dse = ds * math.exp(-x * x)
    th = math.tanh(v * inv_eps)
    level = Fc + dse
    F = level * th + Fv * v
    D = -2.0 * inv_vs * x * dse * th + level * (1.0 - th * th) * inv_eps + Fv
    return F, D


@njit(cache=True)
def friction_pair(v, fr, out_F, out_D):
    """Stacked friction: ``fr`` is (5, 2n) = Fc, ds, inv_vs, inv_eps, Fv for [joint, motor]; the
    joint law is evaluated at ``v[:n]`` and the motor law at ``v[n:]``."""
    for j in range(v.size):
        out_F[j], out_D[j] = stribeck(v[j], fr[0, j], fr[1, j], fr[2, j], fr[3, j], fr[4, j])


def friction_table(fj, fm, eta) -> np.ndarray:
    """The (5, 2n) parameter table of ``friction_pair``: joint law, then the motor law carried to
    the joint side (``eta F_m(eta v)``: levels x eta, viscous x eta^2, speeds / eta)."""
    n = len(eta)
    b = lambda x: np.broadcast_to(np.asarray(x, float), (n,))
    Fc = np.concatenate([b(fj.coulomb), eta * b(fm.coulomb)])
    ds = np.concatenate([b(fj.static) - b(fj.coulomb), eta * (b(fm.static) - b(fm.coulomb))])
    inv_vs = np.concatenate([1.0 / b(fj.stribeck_velocity), eta / b(fm.stribeck_velocity)])
    inv_eps = np.concatenate([1.0 / b(fj.smoothing_velocity), eta / b(fm.smoothing_velocity)])
    Fv = np.concatenate([b(fj.viscous), eta * eta * b(fm.viscous)])
    return np.ascontiguousarray(np.vstack([Fc, ds, inv_vs, inv_eps, Fv]))
