"""ADRC with dynamic feedforward: the cascade of Fig. 6 (Eq. 19-20) and the second-order Fig. 4.

Motor side throughout: ``y`` = encoder [motor rad], ``q_m = eta q_ref`` [motor rad], velocities
[motor rad/s], ``u_v``, ``u1`` [motor rad/s], ``u_a``, ``u_i`` [motor rad/s^2], ``u``, ``u_ff`` [A].

Cascade, per sample (``eso_timing="aligned"``, the default)::

    position task, every h1 (Eq. 19):
        e = z11 - y_k                       z11 = ESO1 estimate of y at t_k
        e1 = q_m(t_k) - z11;  u_v = beta1 fal(e1, 0.5, 1.0)
        u1_fb = sat(u_v - z12)                           feedback part, limited (+ low-pass)
        ESO1 input u1 = u1_fb + mean reference speed over [t_k, t_k + h1]
        z11 += h1 (z12 - beta01 e + u1);  z12 -= h1 beta02 fal(e, 0.5, h1)   -> estimates at t_{k+1}
        (z12 held while the current was limited: eso1_freeze_on_saturation)
    velocity task, every h2 (Eq. 20):
        u1 = sat(u1_fb + eta qd_ref(t_k))                velocity feedforward at every h2
        e = z21 - x2_k
        e2 = u1 - z21;  u_a = beta2 fal(e2, 0.5, 1.0);  u_i = u_a - z22
        u = sat(F(u_i / b0 + u_ff(t_k)))                 current command, filtered, limited (+ low-pass)
        u_i <- b0 (u - u_ff)                              the feedback part actually applied
        z21 += h2 (z22 - beta03 e + u_i + eta qdd_ref);  z22 -= h2 beta04 fal(e, 0.5, h2)

(``velocity_feedforward = "position"`` adds ``eta qd_ref(t_k)`` to ``u1`` at h1 and holds it;
``eta qdd_ref`` enters the observer only with ``feedforward = "full"``, see below.)

The observer of the velocity channel sees ``b0 (u - u_ff)``: with ``u = u_m + u_ff`` and
``u_ff = I_pre``, Eq. 9-12 give ``x2' = B0 u + F1 + F2 = B0 (u - I_pre) + F2``, so the input that
drives ``x2`` beyond what the feedforward cancels is ``b0 (u - u_ff) = u_i`` (after limits), and
``z22`` estimates ``F2``. Eq. 20's ``b0 u_i - b0 u_ff`` multiplies ``u_i`` (already an
acceleration) by ``b0`` a second time; we read it as ``b0 (u_m + u_ff) - b0 u_ff``.

Our ``u_ff`` comes from ``inverse_dynamics``, which also contains the rotor inertia
``eta^2 J_m qdd``: part of ``u_ff`` accelerates the rotor along the reference, so
``x2' = u_i + eta qdd_ref + F2`` and the observer input is ``u_i + eta qdd_ref``
(``eso_reference_acceleration``). See docs/controllers.md.
"""

from __future__ import annotations

import numpy as np

from .._infra.jit import njit
from ._ops import limit, limit_filter, low_pass_gain
from .base import (ControllerBase, current_filter_params, current_filter_state, position_inputs,
                   record_types, reset_feedback, sample_feedback)
from .config import ADRC2Config, ADRCConfig, check_config_kind, vff_mode
from .eso import (bandwidth_gains, discrete_eso_correct, discrete_eso_gains, discrete_eso_predict,
                  eso_error, euler_eso_predict)
from .primitives import biquad_hold, biquad_step, fal

__all__ = ["CascadeADRC", "SecondOrderADRC"]

#: observer kinds of the parameter records (``eso``)
ESO_EULER, ESO_EXACT = 0, 1
#: velocity feedforward modes (``vff``)
VFF_OFF, VFF_VELOCITY, VFF_POSITION = 0, 1, 2
_VFF = {"off": VFF_OFF, "velocity": VFF_VELOCITY, "position": VFF_POSITION}


# ---------------------------------------------------------------------------- ESO dispatch
@njit(refcount=False)
def eso_correct(kind, z, y, e, L, live, use_live):
    """The measurement half of an ESO step (Euler: the error only; exact: the correction)."""
    if kind == ESO_EXACT:
        discrete_eso_correct(z, y, L, e, live, use_live)
    else:
        eso_error(z, y, e)


@njit(refcount=False)
def eso_predict(kind, z, e, u, h, beta, alpha, delta, live, use_live):
    """The input half of an ESO step (Euler step of Eq. 19/20/30, or the exact prediction)."""
    if kind == ESO_EXACT:
        discrete_eso_predict(z, u, h)
    else:
        euler_eso_predict(z, e, u, h, beta, alpha, delta, live, use_live)


def _eso_params(kind: str, h, betas, alphas, deltas, omega_o, order, n):
    """``(kind, beta, alpha, delta, L)`` arrays of one observer (unused ones are zeros/ones)."""
    s = order + 1
    ones = np.ones((s, n))
    if kind == "nonlinear":
        beta = np.array([np.broadcast_to(np.asarray(b, float), (n,)) for b in betas], dtype=float)
        alpha = np.array([np.broadcast_to(np.asarray(a, float), (n,)) for a in alphas])
        delta = np.array([np.broadcast_to(np.asarray(d, float), (n,)) for d in deltas])
        return ESO_EULER, beta, alpha, delta, np.zeros((s, n))
    w = np.broadcast_to(np.asarray(omega_o, float), (n,))
    if kind == "linear_euler":
        beta = np.array([np.broadcast_to(b, (n,)) for b in bandwidth_gains(w, order)])
        return ESO_EULER, beta, ones, ones.copy(), np.zeros((s, n))
    return ESO_EXACT, np.zeros((s, n)), ones, ones.copy(), discrete_eso_gains(h, w, order)


# ---------------------------------------------------------------------------- cascade ADRC
CascadeADRCParams, CascadeADRCState = record_types(
    "CascadeADRC",
    ("h1", "h2", "P", "inv_h1", "eso1", "beta_e1", "alpha_e1", "delta_e1", "L1",
     "eso2", "beta_e2", "alpha_e2", "delta_e2", "L2", "beta1", "beta2", "law_alpha", "law_delta",
     "v_max", "c1", "filt1", "c2", "filt2", "vff", "aligned", "add_acc", "freeze", "iq_filt",
     "iq_coef"),
    ("z1", "e_o1", "live1", "z2", "e_o2", "live2", "z11", "z12", "z21", "z22", "e1", "u1",
     "u1_fb", "u1_eso", "u1_clip", "e2", "u_i", "u_ff", "u_clip", "sat2", "tmp", "iq_z"), __name__)


@njit(refcount=False)
def adrc_reset(p, s, y0):
    """Start at rest at ``y0``: ESO1 at ``(y0, 0)``, ESO2 at ``(0, 0)``, ``u1 = 0``,
    ``u = sat(u_ff[0])``."""
    z1, z2, e_o1, e_o2 = s.z1, s.z2, s.e_o1, s.e_o2
    live1, live2, z11, z12 = s.live1, s.live2, s.z11, s.z12
    z21, z22, u1, u1_fb = s.z21, s.z22, s.u1, s.u1_fb
    u1_eso, u_i, e1, e2 = s.u1_eso, s.u_i, s.e1, s.e2
    u_ff, u_ff_table, u, sat2 = s.u_ff, p.u_ff_table, s.u, s.sat2
    i_max = p.i_max
    reset_feedback(p, s, y0)
    for j in range(y0.size):
        z1[0, j] = y0[j]
        z1[1, j] = 0.0
        z2[0, j] = 0.0
        z2[1, j] = 0.0
        e_o1[j] = 0.0
        e_o2[j] = 0.0
        live1[j] = 1.0
        live2[j] = 1.0
        z11[j] = y0[j]
        z12[j] = 0.0
        z21[j] = 0.0
        z22[j] = 0.0
        u1[j] = 0.0
        u1_fb[j] = 0.0
        u1_eso[j] = 0.0
        u_i[j] = 0.0
        e1[j] = 0.0
        e2[j] = 0.0
        u_ff[j] = u_ff_table[0, j]
        u[j] = limit(u_ff[j], i_max[j])
        sat2[j] = False
    if p.iq_filt:                     # the current filter at rest at the first command
        biquad_hold(s.u_ff, p.iq_coef, s.iq_z)


@njit(refcount=False)
def adrc_position(p, s, k, y):
    """Position task of the cascade ADRC at tick ``k`` (period h1), Eq. 19.

    ``e = z11 - y_k``; ``e1 = q_m - z11``; ``u1 = sat(beta1 fal(e1, alpha, delta) - z12)`` (+ the
    velocity feedforward, see the module docstring); ESO1 step with the velocity command that acts
    over ``[t_k, t_k + h1]`` (``aligned``) or the previous one (``paper`` order, Eq. 19 literal).
    """
    vff, td_ref_on, N, P = p.vff, p.td_ref_on, p.N, p.P
    inv_h1 = p.inv_h1
    z11, z1, z12, e1 = s.z11, s.z1, s.z12, s.e1
    tmp, q_m, beta1, qd_m = s.tmp, s.q_m, p.beta1, s.qd_m
    law_alpha, law_delta, u1_eso, u1 = p.law_alpha, p.law_delta, s.u1_eso, s.u1
    u1_fb, v_max, qm_ref, live1 = s.u1_fb, p.v_max, p.qm_ref, s.live1
    sat2 = s.sat2
    kr = position_inputs(p, s, k, y)
    n = y.size
    if p.freeze:                      # current limited since the last position sample: hold z12
        for j in range(n):
            live1[j] = 0.0 if sat2[j] else 1.0
            sat2[j] = False
    eso_correct(p.eso1, s.z1, s.y_pos, s.e_o1, p.L1, s.live1, p.freeze)
    if not p.aligned:                 # Eq. 19 order: previous u1, z -> t_{k+1}
        eso_predict(p.eso1, s.z1, s.e_o1, s.u1_eso, p.h1, p.beta_e1, p.alpha_e1, p.delta_e1,
                    s.live1, p.freeze)
    for j in range(n):
        z11[j] = z1[0, j]
        z12[j] = z1[1, j]
        e1[j] = q_m[j] - z11[j]
        tmp[j] = beta1[j] * fal(e1[j], law_alpha[j], law_delta[j]) - z12[j]
        if vff == VFF_POSITION:     # eta qd_ref(t_k), held over h1
            tmp[j] = tmp[j] + qd_m[j]
    limit_filter(s.tmp, p.v_max, p.c1, p.filt1, s.u1_fb, s.u1_clip, False, s.sat2)
    for j in range(n):
        if vff == VFF_VELOCITY:
            # feedback part here, eta qd_ref added every h2; ESO1 input: the mean velocity
            # command over [t_k, t_k + h1], exact for the reference
            if not td_ref_on:
                kn = kr + P if kr + P < N else N - 1
                v = (qm_ref[kn, j] - qm_ref[kr, j]) * inv_h1 + u1_fb[j]
            else:                     # arranged command: its TD speed
                v = qd_m[j] + u1_fb[j]
            u1_eso[j] = limit(v, v_max[j])
        else:
            u1[j] = u1_fb[j]
            u1_eso[j] = u1_fb[j]
    if p.aligned:                     # the u1 that acts over [t_k, t_k + h1]
        eso_predict(p.eso1, s.z1, s.e_o1, s.u1_eso, p.h1, p.beta_e1, p.alpha_e1, p.delta_e1,
                    s.live1, p.freeze)


@njit(refcount=False)
def adrc_velocity(p, s, k, y):
    """Velocity task of the cascade ADRC at tick ``k`` (period h2), Eq. 20.

    ``u1 = sat(u1_fb + eta qd_ref)``; ``e = z21 - x2``; ``u_i = beta2 fal(u1 - z21) - z22``;
    ``u = sat(u_i / b0 + u_ff)``; ESO2 step with the applied ``u_i = b0 (u - u_ff)`` (+ ``eta
    qdd_ref`` with ``add_acc``).
    """
    vff, td_ref_on, add_acc, aligned = p.vff, p.td_ref_on, p.add_acc, p.aligned
    u_ff, u_ff_table, u1, qdm_ref = s.u_ff, p.u_ff_table, s.u1, p.qdm_ref
    qd_m, v_max, u1_fb, z21 = s.qd_m, p.v_max, s.u1_fb, s.z21
    z2, z22, e2, tmp = s.z2, s.z22, s.e2, s.tmp
    beta2, law_alpha, law_delta, inv_b0 = p.beta2, p.law_alpha, p.law_delta, p.inv_b0
    u_i, b0, u, qddm_ref = s.u_i, p.b0, s.u, p.qddm_ref
    kr = sample_feedback(p, s, k, y)
    n = y.size
    for j in range(n):
        u_ff[j] = u_ff_table[kr, j]
        if vff == VFF_VELOCITY:     # u1 = sat(u1_fb + eta qd_ref(t_k))
            qd = qdm_ref[kr, j] if not td_ref_on else qd_m[j]
            u1[j] = limit(u1_fb[j] + qd, v_max[j])
    eso_correct(p.eso2, s.z2, s.y_vel, s.e_o2, p.L2, s.live2, False)
    if not aligned:
        eso_predict(p.eso2, s.z2, s.e_o2, s.u_i, p.h2, p.beta_e2, p.alpha_e2, p.delta_e2,
                    s.live2, False)
    for j in range(n):
        z21[j] = z2[0, j]
        z22[j] = z2[1, j]
        e2[j] = u1[j] - z21[j]
        u_a = beta2[j] * fal(e2[j], law_alpha[j], law_delta[j])
        tmp[j] = (u_a - z22[j]) * inv_b0[j] + u_ff[j]     # u_m + u_ff
    if p.iq_filt:                     # low-pass and notches on the command, before its limit
        biquad_step(s.tmp, p.iq_coef, s.iq_z)
    limit_filter(s.tmp, p.i_max, p.c2, p.filt2, s.u, s.u_clip, p.freeze, s.sat2)
    for j in range(n):
        u_i[j] = (u[j] - u_ff[j]) * b0[j]                 # u_i applied = b0 (u - u_ff)
        if add_acc:                 # observer input u_i + eta qdd_ref
            tmp[j] = u_i[j] + qddm_ref[kr, j]
            if not aligned:         # the paper order feeds it at the next sample
                u_i[j] = tmp[j]
    if aligned:
        u_in = s.tmp if add_acc else s.u_i
        eso_predict(p.eso2, s.z2, s.e_o2, u_in, p.h2, p.beta_e2, p.alpha_e2, p.delta_e2,
                    s.live2, False)


class CascadeADRC(ControllerBase):
    """Cascade ADRC based on dynamic feedforward (Fig. 6, Eq. 19-20), a Controller.

    Parameters
    ----------
    config : ADRCConfig
        From :func:`~adrcarm.control.load_controller_config` (``kind="adrc"``).
    robot : Robot
        The controller's **nominal** model: ``drives`` (k_m, eta, J_m, i_peak), ``qd_max``,
        ``inverse_dynamics``/``gravity`` (feedforward) and ``mass_matrix``/``q_home`` (only for
        ``b0_inertia = "rotor+link"``). Never the plant's true robot unless you mean "no model error".
    reference : JointReference
        Joint-side reference sampled at the tick; row ``k`` is read at tick ``k`` (the last row is
        held past the end).
    tick : float
        Simulator tick [s] (must equal ``config.tick``).
    u_ff : (N, n) array, optional
        A precomputed feedforward table [A]; default ``feedforward_current(robot, reference,
        config.feedforward)`` computed here, before the run.

    Notes
    -----
    Tasks: ``"position"`` (period h1, listed first, :func:`adrc_position`), ``"velocity"`` (period
    h2, :func:`adrc_velocity`). Probes (rows of ``state.probes``): ``z11, z12`` (ESO1 estimates
    used by the law at the last position sample: instant t_k), ``z21, z22`` (ESO2, same
    convention), ``u1`` [motor rad/s], ``u_ff``, ``u`` [A], ``q_m`` [motor rad] (the reference used).
    """

    def __init__(self, config: ADRCConfig, robot, reference, tick: float | None = None, u_ff=None):
        check_config_kind(config, "adrc")
        tick = config.tick if tick is None else tick
        common = self._common(config, robot, reference, tick, u_ff, config.h2)
        n = self.n
        c = config
        e1 = _eso_params(c.eso, c.h1, [c.beta01, c.beta02], [1.0, c.eso1_alpha], [1.0, c.eso1_delta],
                         c.omega_o1, 1, n)
        e2 = _eso_params(c.eso, c.h2, [c.beta03, c.beta04], [1.0, c.eso2_alpha], [1.0, c.eso2_delta],
                         c.omega_o2, 1, n)
        a = c.law_alpha if c.law == "nonlinear" else np.ones(n)
        c1, c2 = low_pass_gain(c.u1_filter_hz, c.h1), low_pass_gain(c.u_filter_hz, c.h2)
        v = lambda x: np.array(np.broadcast_to(np.asarray(x, float), (n,)))   # own, writable: one record type
        self.params = CascadeADRCParams(
            **common, h1=float(c.h1), h2=float(c.h2), P=int(round(c.h1 / tick)),
            inv_h1=float(1.0 / c.h1),
            eso1=e1[0], beta_e1=e1[1], alpha_e1=e1[2], delta_e1=e1[3], L1=e1[4],
            eso2=e2[0], beta_e2=e2[1], alpha_e2=e2[2], delta_e2=e2[3], L2=e2[4],
            beta1=v(c.beta1), beta2=v(c.beta2), law_alpha=v(a), law_delta=v(c.law_delta),
            v_max=v(self.v_max), c1=v(c1), filt1=bool(np.any(np.asarray(c.u1_filter_hz) > 0)),
            c2=v(c2), filt2=bool(np.any(np.asarray(c.u_filter_hz) > 0)),
            vff=_VFF[vff_mode(c.velocity_feedforward)], aligned=c.eso_timing == "aligned",
            # the rotor part of u_ff accelerates the rotor along the reference: tell ESO2
            add_acc=bool(c.eso_reference_acceleration) and c.feedforward == "full",
            # outer-loop anti-windup: while the current is limited the velocity loop cannot
            # deliver u1; ESO1 would integrate that shortfall into z12 (a windup through the cascade)
            freeze=bool(c.eso1_freeze_on_saturation), **current_filter_params(c))
        self.state = self._state(
            CascadeADRCState, ("z11", "z12", "z21", "z22", "u1", "u_ff", "u", "q_m"),
            {"z1": np.zeros((2, n)), "z2": np.zeros((2, n)), "sat2": np.zeros(n, dtype=np.bool_),
             "iq_z": current_filter_state(n)})
        self._task_fns = [("position", c.h1, adrc_position), ("velocity", c.h2, adrc_velocity)]
        self._reset_fn = adrc_reset


# ---------------------------------------------------------------------------- second order
SecondOrderADRCParams, SecondOrderADRCState = record_types(
    "SecondOrderADRC",
    ("h", "eso", "beta_e", "alpha_e", "delta_e", "L", "kp", "kd", "alpha1", "alpha2", "law_delta",
     "c", "filt", "aligned", "add_acc"),
    ("z", "e_o", "live", "z1", "z2", "z3", "e1", "e2", "u_i", "u_ff", "u_clip", "sat", "tmp"), __name__)


@njit(refcount=False)
def adrc2_reset(p, s, y0):
    """Start at rest at ``y0``: ESO at ``(y0, 0, 0)``, ``u = sat(u_ff[0])``."""
    z, e_o, live, z1 = s.z, s.e_o, s.live, s.z1
    z2, z3, u_i, e1 = s.z2, s.z3, s.u_i, s.e1
    e2, u_ff, u_ff_table, u = s.e2, s.u_ff, p.u_ff_table, s.u
    i_max = p.i_max
    reset_feedback(p, s, y0)
    for j in range(y0.size):
        z[0, j] = y0[j]
        z[1, j] = 0.0
        z[2, j] = 0.0
        e_o[j] = 0.0
        live[j] = 1.0
        z1[j] = y0[j]
        z2[j] = 0.0
        z3[j] = 0.0
        u_i[j] = 0.0
        e1[j] = 0.0
        e2[j] = 0.0
        u_ff[j] = u_ff_table[0, j]
        u[j] = limit(u_ff[j], i_max[j])


@njit(refcount=False)
def adrc2_update(p, s, k, y):
    """The one task of the second-order ADRC (Fig. 4, Eq. 30/32), period h.

    ``e = z1 - y_k``; ``u0 = kp fal(q_m - z1, a1, d) + kd fal(eta qd_ref - z2, a2, d)``;
    ``u_i = u0 - z3``; ``u = sat(u_i / b0 + u_ff)``; ESO step with ``u_i = b0 (u - u_ff)``.
    """
    add_acc, aligned = p.add_acc, p.aligned
    u_ff, u_ff_table, z1, z = s.u_ff, p.u_ff_table, s.z1, s.z
    z2, z3, e1, e2 = s.z2, s.z3, s.e1, s.e2
    tmp, q_m, qd_m, kp = s.tmp, s.q_m, s.qd_m, p.kp
    kd, inv_b0, alpha1, law_delta = p.kd, p.inv_b0, p.alpha1, p.law_delta
    alpha2, u_i, b0, u = p.alpha2, s.u_i, p.b0, s.u
    qddm_ref = p.qddm_ref
    kr = position_inputs(p, s, k, y)
    n = y.size
    for j in range(n):
        u_ff[j] = u_ff_table[kr, j]
    eso_correct(p.eso, s.z, s.y_pos, s.e_o, p.L, s.live, False)
    if not aligned:
        eso_predict(p.eso, s.z, s.e_o, s.u_i, p.h, p.beta_e, p.alpha_e, p.delta_e, s.live, False)
    for j in range(n):
        z1[j] = z[0, j]
        z2[j] = z[1, j]
        z3[j] = z[2, j]
        e1[j] = q_m[j] - z1[j]
        e2[j] = qd_m[j] - z2[j]
        u0 = (kp[j] * fal(e1[j], alpha1[j], law_delta[j])
              + kd[j] * fal(e2[j], alpha2[j], law_delta[j]))
        tmp[j] = (u0 - z3[j]) * inv_b0[j] + u_ff[j]
    limit_filter(s.tmp, p.i_max, p.c, p.filt, s.u, s.u_clip, False, s.sat)
    for j in range(n):
        u_i[j] = (u[j] - u_ff[j]) * b0[j]
        if add_acc:
            tmp[j] = u_i[j] + qddm_ref[kr, j]
            if not aligned:
                u_i[j] = tmp[j]
    if aligned:
        u_in = s.tmp if add_acc else s.u_i
        eso_predict(p.eso, s.z, s.e_o, u_in, p.h, p.beta_e, p.alpha_e, p.delta_e, s.live, False)


class SecondOrderADRC(ControllerBase):
    """Second-order ADRC with current feedforward (Fig. 4): one loop from position to current.

    Per sample (period h)::

        e = z1 - y_k                               (3-state ESO, Eq. 30 with Eq. 32 gains)
        e1 = q_m - z1,  e2 = eta qd_ref - z2
        u0 = kp fal(e1, a1, d) + kd fal(e2, a2, d)     PD-type law (linear by default)
        u_i = u0 - z3,  u = sat(u_i / b0 + u_ff),  u_i <- b0 (u - u_ff)
        z <- Euler / exact step with input u_i

    Parameters are as :class:`CascadeADRC` with an :class:`ADRC2Config`. Task ``"position"`` at
    period h (:func:`adrc2_update`). Probes: ``z1, z2, z3, u_ff, u, q_m``.
    """

    def __init__(self, config: ADRC2Config, robot, reference, tick: float | None = None, u_ff=None):
        check_config_kind(config, "adrc2")
        tick = config.tick if tick is None else tick
        common = self._common(config, robot, reference, tick, u_ff, config.h, with_velocity=False)
        c = config
        n = self.n
        e = _eso_params(c.eso, c.h, [c.beta01, c.beta02, c.beta03], [1.0, c.eso_alpha2, c.eso_alpha3],
                        [1.0, c.eso_delta, c.eso_delta], c.omega_o, 2, n)
        if c.law == "nonlinear":
            a1, a2 = c.law_alpha1, c.law_alpha2
        else:
            a1 = a2 = np.ones(n)
        v = lambda x: np.array(np.broadcast_to(np.asarray(x, float), (n,)))   # own, writable: one record type
        self.params = SecondOrderADRCParams(
            **common, h=float(c.h), eso=e[0], beta_e=e[1], alpha_e=e[2], delta_e=e[3], L=e[4],
            kp=v(c.kp), kd=v(c.kd), alpha1=v(a1), alpha2=v(a2), law_delta=v(c.law_delta),
            c=v(low_pass_gain(c.u_filter_hz, c.h)), filt=bool(np.any(np.asarray(c.u_filter_hz) > 0)),
            aligned=c.eso_timing == "aligned",
            add_acc=bool(c.eso_reference_acceleration) and c.feedforward == "full")
        self.state = self._state(
            SecondOrderADRCState, ("z1", "z2", "z3", "u_ff", "u", "q_m"),
            {"z": np.zeros((3, n)), "sat": np.zeros(n, dtype=np.bool_)})
        self._task_fns = [("position", c.h, adrc2_update)]
        self._reset_fn = adrc2_reset
