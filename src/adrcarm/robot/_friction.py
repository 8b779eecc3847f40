"""The Stribeck friction law, compiled: the one copy that every friction value in adrcarm comes from.

:class:`adrcarm.robot.Friction` (``torque`` / ``derivative``), the robot's joint-plus-motor
``friction`` / ``friction_derivative`` and the plant's kernels (:mod:`adrcarm.plant.kernels`) all
call :func:`stribeck`. It is compiled with :func:`adrcarm._infra.jit.njit`, whose disk cache is keyed on
a hash of every adrcarm source: numba's own ``cache=True`` kept an old copy of this law inside a
cached caller after an edit; here an edit anywhere invalidates every cached caller.
"""

from __future__ import annotations

import math

import numpy as np
from .._infra.jit import njit


@njit
def stribeck(v, Fc, ds, inv_vs, inv_eps, Fv):
    """The friction ``F`` of Eq. 4 (and ``tau_mf`` of Eq. 1), a smooth Coulomb-Stribeck-viscous law,
    and its derivative in ``v``::

        F(v) = [Fc + ds exp(-(v/vs)^2)] tanh(v/eps) + Fv v,    ds = Fs - Fc

    with ``inv_vs = 1/vs`` and ``inv_eps = 1/eps``. Returns ``(F, dF/dv)``.
    """
    x = v * inv_vs
    dse = ds * math.exp(-x * x)
    th = math.tanh(v * inv_eps)
    level = Fc + dse
    F = level * th + Fv * v
    D = -2.0 * inv_vs * x * dse * th + level * (1.0 - th * th) * inv_eps + Fv
    return F, D


@njit
def stribeck_columns(v, Fc, ds, inv_vs, inv_eps, Fv, out_F, out_D):
    """:func:`stribeck` over a ``(m, n)`` array of speeds, column ``j`` with the ``j``-th parameters."""
    for r in range(v.shape[0]):
        for j in range(v.shape[1]):
            out_F[r, j], out_D[r, j] = stribeck(v[r, j], Fc[j], ds[j], inv_vs[j], inv_eps[j], Fv[j])


@njit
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
