"""Compiled per-joint arithmetic of a plant substep (everything but Pinocchio's ABA).

A substep of the plant is a handful of element-wise formulas over six joints; written with NumPy
each formula is a separate call whose fixed overhead (about 0.5 us) dwarfs the arithmetic, so a
substep cost ~30 NumPy calls. Numba compiles the same formulas into one call before and one after
the ABA. The formulas are those of :mod:`adrcarm.plant.plant` (module docstring); the friction
law is the robot's own compiled one (:mod:`adrcarm.robot._friction`); tests check both against
the robot's functions.
"""

from __future__ import annotations

from numba import njit

from ..robot._friction import stribeck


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
