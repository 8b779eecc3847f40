"""Compiled per-joint arithmetic of a plant substep (everything but Pinocchio's ABA).

A substep of the plant is a handful of element-wise formulas over six joints; written with NumPy
each formula is a separate call whose fixed overhead (about 0.5 us) dwarfs the arithmetic, so a
substep cost ~30 NumPy calls. Numba compiles the same formulas into one call before and one after
the ABA. The formulas are those of :mod:`adrcarm.plant.plant` (module docstring) and of
:class:`adrcarm.robot.Friction`; tests check both against the robot's own functions.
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


@njit(cache=True)
def rigid_pre(i, kt, v, J_a, h, fr, has_friction, tau_load, arm, tau):
    """Rigid joint: ABA inputs of ``(M + J_a + h D) a = tau_m - F(v) - tau_load - nle``."""
    n = v.size
    for j in range(n):
        F = 0.0
        D = 0.0
        if has_friction:
            F1, D1 = stribeck(v[j], fr[0, j], fr[1, j], fr[2, j], fr[3, j], fr[4, j])
            k = n + j
            F2, D2 = stribeck(v[j], fr[0, k], fr[1, k], fr[2, k], fr[3, k], fr[4, k])
            F = F1 + F2
            D = D1 + D2
        arm[j] = J_a[j] + h * D
        tau[j] = kt[j] * i[j] - F - tau_load[j]


@njit(cache=True)
def rigid_post(a, h, q, v, i, i_c, decay):
    """Symplectic Euler update and the exact current-loop step, in place."""
    for j in range(q.size):
        v[j] += h * a[j]
        q[j] += h * v[j]
        i[j] = i_c[j] + (i[j] - i_c[j]) * decay[j]


@njit(cache=True)
def elastic_pre(i, kt, q, v, theta, w, K, C, hC, Pm0, h, fr, has_friction, on_link, tau_load,
                arm, tau, r_m, P_m):
    """Elastic joint: the motor row eliminated, ABA inputs of the link row (Schur complement)."""
    n = q.size
    for j in range(n):
        s = K[j] * (theta[j] - q[j]) + C[j] * (w[j] - v[j])
        Fj = 0.0
        Dj = 0.0
        Fm = 0.0
        Dm = 0.0
        if has_friction:
            x = v[j] if on_link else w[j]
            Fj, Dj = stribeck(x, fr[0, j], fr[1, j], fr[2, j], fr[3, j], fr[4, j])
            k = n + j
            Fm, Dm = stribeck(w[j], fr[0, k], fr[1, k], fr[2, k], fr[3, k], fr[4, k])
            if not on_link:  # all friction at the gear: F_j(w) + eta F_m(eta w)
                Fm += Fj
                Dm += Dj
                Fj = 0.0
                Dj = 0.0
        r = kt[j] * i[j] - s - Fm
        P = Pm0[j] + h * Dm
        g = hC[j] / P
        arm[j] = hC[j] - hC[j] * g + h * Dj
        tau[j] = s - Fj - tau_load[j] + g * r
        r_m[j] = r
        P_m[j] = P


@njit(cache=True)
def elastic_post(a, h, hC, r_m, P_m, q, v, theta, w, i, i_c, decay):
    """Link and motor velocity and position updates and the current-loop step, in place."""
    for j in range(q.size):
        dv = h * a[j]
        v[j] += dv
        w[j] += (h * r_m[j] + hC[j] * dv) / P_m[j]
        q[j] += h * v[j]
        theta[j] += h * w[j]
        i[j] = i_c[j] + (i[j] - i_c[j]) * decay[j]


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
