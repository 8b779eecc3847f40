"""The PI baseline of Fig. 8 (Eq. 36-38), motor side, with anti-windup and optional feedforward.

Per sample::

    TD on the feedback (Eq. 36), every h0 = h2:  x1, x2
    position task, every h1 (Eq. 37):
        e1 = q_m - x1;  e0 += h1 e1 (anti-windup)
        u1 = sat(beta0 fal(e0, 0.25, 1) + beta1 fal(e1, 0.5, 1))                    [motor rad/s]
        (+ eta qd_ref if velocity_feedforward: at every h2 for "velocity", held for "position")
    velocity task, every h2 (Eq. 38):
        e3 = u1 - x2;  e2 += h2 e3 (anti-windup)
        u = beta2 fal(e2, 0.25, 1) + beta3 fal(e3, 0.5, 1)                          [motor rad/s^2]
        i = sat(F(u / b0 [+ u_ff]))                                                  [A]

``F`` is the current-command filter (a low-pass and two notches, off by default:
:func:`~adrcarm.control.config.current_filter`), before the limit; the anti-windup judges the
saturation on the filtered command.

Eq. 38's ``u`` is read as an acceleration command and the current is ``u / b0`` with the same
``b0 = zeta k_m / J_m`` as the ADRC: with ``beta3 = 10000`` any other reading (a current per
motor rad/s) would ask for 10^4 A per rad/s.

Anti-windup of each integrator (``anti_windup``):

* ``"clamp"`` (conditional integration): the integrator does not move in a sample where the
  loop output is saturated and the error would drive it further into saturation;
* ``"none"``.

Back-calculation (``e_int += h (e + k_t (u_sat - u_raw) / beta_int)``) is not offered: when the P
term alone exceeds the limit (a large speed error through ``beta3 fal(e3, 0.5, 1)``) it drives the
``fal(e, 0.25)`` integrator to large values of the opposite sign, a windup of its own
(docs/controllers.md).

The saturation that matters for the velocity integrator is the current limit (``i_peak``); for the
position integrator the velocity-command limit.
"""

from __future__ import annotations

import numpy as np

from .._infra.jit import njit
from ._ops import limit, limit_filter, low_pass_gain
from .base import (ControllerBase, current_filter_params, current_filter_state, position_inputs,
                   record_types, reset_feedback, sample_feedback)
from .config import IndustrialConfig, PIConfig, check_config_kind, vff_mode
from .primitives import biquad_hold, biquad_step, fal

__all__ = ["CascadePI", "IndustrialCascade"]

VFF_OFF, VFF_VELOCITY, VFF_POSITION = 0, 1, 2
_VFF = {"off": VFF_OFF, "velocity": VFF_VELOCITY, "position": VFF_POSITION}

CascadePIParams, CascadePIState = record_types(
    "CascadePI",
    ("h1", "h2", "beta0", "beta1", "beta2", "beta3", "int_alpha", "prop_alpha", "fal_delta",
     "has_i1", "has_i2", "v_max", "c1", "filt1", "c2", "filt2", "vff", "ff_on", "clamp",
     "iq_filt", "iq_coef"),
    ("x1", "x2", "e0", "e1", "e2", "e3", "u1", "u1_fb", "u1_clip", "u_acc", "u_ff", "u_clip",
     "raw", "v_excess", "sat", "iq_z"), __name__)


@njit(refcount=False)
def integrate_clamped(e_int, e, h, raw, sat, clamp):
    """Advance an integrator ``e_int += h e`` after the output ``raw`` was limited to ``sat``.

    ``clamp`` (conditional integration): the integrator does not move in a sample where the loop
    output is saturated and the error would drive it further into saturation,
    ``(raw - sat) e > 0``.
    """
    for j in range(e.size):
        if not clamp or (raw[j] - sat[j]) * e[j] <= 0.0:
            e_int[j] = e_int[j] + e[j] * h


@njit(refcount=False)
def pi_reset(p, s, y0):
    """Start at rest at ``y0``: integrators zero, ``u1 = 0``, current ``sat(u_ff[0])`` (0 without
    feedforward)."""
    ff_on = p.ff_on
    x1, x2, e0, e1 = s.x1, s.x2, s.e0, s.e1
    e2, e3, u1, u1_fb = s.e2, s.e3, s.u1, s.u1_fb
    u_acc, v_excess, u_ff, u = s.u_acc, s.v_excess, s.u_ff, s.u
    u_ff_table, i_max = p.u_ff_table, p.i_max
    reset_feedback(p, s, y0)
    for j in range(y0.size):
        x1[j] = y0[j]
        x2[j] = 0.0
        e0[j] = 0.0
        e1[j] = 0.0
        e2[j] = 0.0
        e3[j] = 0.0
        u1[j] = 0.0
        u1_fb[j] = 0.0
        u_acc[j] = 0.0
        v_excess[j] = 0.0
        u_ff[j] = u_ff_table[0, j] if ff_on else 0.0
        u[j] = limit(u_ff[j], i_max[j])
    if p.iq_filt:                     # the current filter at rest at the first command
        biquad_hold(s.u_ff, p.iq_coef, s.iq_z)


@njit(refcount=False)
def pi_position(p, s, k, y):
    """Position task of the PI cascade at tick ``k`` (period h1), Eq. 37.

    ``e1 = q_m - x1``; ``u1 = sat(beta0 fal(e0, 0.25, 1) + beta1 fal(e1, 0.5, 1))`` (+ ``eta
    qd_ref`` held, ``velocity_feedforward = "position"``); ``e0 += h1 e1`` (anti-windup).
    """
    has_i1, vff = p.has_i1, p.vff
    x1, y_pos, e1, raw = s.x1, s.y_pos, s.e1, s.raw
    q_m, beta1, prop_alpha, fal_delta = s.q_m, p.beta1, p.prop_alpha, p.fal_delta
    qd_m, beta0, e0, int_alpha = s.qd_m, p.beta0, s.e0, p.int_alpha
    u1, u1_fb, v_excess = s.u1, s.u1_fb, s.v_excess
    position_inputs(p, s, k, y)
    n = y.size
    for j in range(n):
        x1[j] = y_pos[j]
        e1[j] = q_m[j] - x1[j]
        r = beta1[j] * fal(e1[j], prop_alpha[j], fal_delta[j])
        if has_i1:
            r = r + beta0[j] * fal(e0[j], int_alpha[j], fal_delta[j])
        if vff == VFF_POSITION:
            r = r + qd_m[j]
        raw[j] = r
    limit_filter(s.raw, p.v_max, p.c1, p.filt1, s.u1_fb, s.u1_clip, False, s.sat)
    for j in range(n):
        if vff != VFF_VELOCITY:
            u1[j] = u1_fb[j]
        elif has_i1:
            raw[j] = raw[j] + v_excess[j]   # the total excess over the limits of u1
    if has_i1:
        integrate_clamped(s.e0, s.e1, p.h1, s.raw, s.u1_clip, p.clamp)


@njit(refcount=False)
def pi_velocity(p, s, k, y):
    """Velocity task of the PI cascade at tick ``k`` (period h2), Eq. 38.

    ``u1 = sat(u1_fb + eta qd_ref)`` (``velocity_feedforward = "velocity"``); ``e3 = u1 - x2``;
    ``u = beta2 fal(e2, 0.25, 1) + beta3 fal(e3, 0.5, 1)`` [motor rad/s^2];
    ``i = sat(u / b0 [+ u_ff])``; ``e2 += h2 e3`` (anti-windup).
    """
    has_i2, ff_on, vff, td_ref_on = p.has_i2, p.ff_on, p.vff, p.td_ref_on
    x2, y_vel, e3, u_acc = s.x2, s.y_vel, s.e3, s.u_acc
    raw, s_u1, v_excess, beta3 = s.raw, s.u1, s.v_excess, p.beta3
    inv_b0, u_ff, u_ff_table, qdm_ref = p.inv_b0, s.u_ff, p.u_ff_table, p.qdm_ref
    qd_m, u1_fb, v_max, prop_alpha = s.qd_m, s.u1_fb, p.v_max, p.prop_alpha
    fal_delta, beta2, e2, int_alpha = p.fal_delta, p.beta2, s.e2, p.int_alpha
    kr = sample_feedback(p, s, k, y)
    n = y.size
    for j in range(n):
        x2[j] = y_vel[j]
        if vff == VFF_VELOCITY:
            qd = qdm_ref[kr, j] if not td_ref_on else qd_m[j]
            u1 = u1_fb[j] + qd
            s_u1[j] = limit(u1, v_max[j])
            # what the clip cut off: the position integrator must see it too, or e0 winds up
            # while u1 sits at its limit
            v_excess[j] = u1 - s_u1[j]
        e3[j] = s_u1[j] - x2[j]
        acc = beta3[j] * fal(e3[j], prop_alpha[j], fal_delta[j])
        if has_i2:
            acc = acc + beta2[j] * fal(e2[j], int_alpha[j], fal_delta[j])
        u_acc[j] = acc
        r = acc * inv_b0[j]                       # i = u / b0
        if ff_on:
            u_ff[j] = u_ff_table[kr, j]
            r = r + u_ff[j]
        raw[j] = r
    if p.iq_filt:                     # low-pass and notches on the command, before its limit
        biquad_step(s.raw, p.iq_coef, s.iq_z)
    limit_filter(s.raw, p.i_max, p.c2, p.filt2, s.u, s.u_clip, False, s.sat)
    if has_i2:
        integrate_clamped(s.e2, s.e3, p.h2, s.raw, s.u_clip, p.clamp)


class CascadePI(ControllerBase):
    """PI cascade of Fig. 8 with TD feedback (Eq. 36-38), a Controller.

    Parameters
    ----------
    config : PIConfig
        From :func:`~adrcarm.control.load_controller_config` (``kind="pi"``).
    robot : Robot
        Nominal model (``drives``, ``qd_max``; ``inverse_dynamics`` only if ``feedforward`` is on).
    reference : JointReference
        Joint-side reference at the tick.
    tick : float, optional
        Simulator tick [s] (= ``config.tick``).
    u_ff : (N, n) array, optional
        Precomputed feedforward table [A] (used only if ``config.feedforward != "off"``).

    Notes
    -----
    Tasks ``"position"`` (h1, first, :func:`pi_position`) and ``"velocity"`` (h2,
    :func:`pi_velocity`). Probes: ``x1, x2`` (feedback used), ``e0, e2`` (integrator states),
    ``u1`` [motor rad/s], ``u_acc`` [motor rad/s^2], ``u_ff``, ``u`` [A], ``q_m``.
    """

    def __init__(self, config: PIConfig, robot, reference, tick: float | None = None, u_ff=None):
        check_config_kind(config, "pi")
        tick = config.tick if tick is None else tick
        common = self._common(config, robot, reference, tick, u_ff, config.h2)
        c = config
        n = self.n
        v = lambda x: np.array(np.broadcast_to(np.asarray(x, float), (n,)))   # own, writable: one record type
        self.params = CascadePIParams(
            **common, h1=float(c.h1), h2=float(c.h2), beta0=v(c.beta0), beta1=v(c.beta1),
            beta2=v(c.beta2), beta3=v(c.beta3), int_alpha=v(c.int_alpha),
            prop_alpha=v(c.prop_alpha), fal_delta=v(c.fal_delta),
            has_i1=bool(np.any(c.beta0 > 0)), has_i2=bool(np.any(c.beta2 > 0)),
            v_max=v(self.v_max), c1=v(low_pass_gain(c.u1_filter_hz, c.h1)),
            filt1=bool(np.any(np.asarray(c.u1_filter_hz) > 0)),
            c2=v(low_pass_gain(c.u_filter_hz, c.h2)), filt2=bool(np.any(np.asarray(c.u_filter_hz) > 0)),
            vff=_VFF[vff_mode(c.velocity_feedforward)], ff_on=c.feedforward != "off",
            clamp=c.anti_windup == "clamp", **current_filter_params(c))
        self.state = self._state(
            CascadePIState, ("x1", "x2", "e0", "e2", "u1", "u_acc", "u_ff", "u", "q_m"),
            {"sat": np.zeros(n, dtype=np.bool_), "iq_z": current_filter_state(n)})
        self._task_fns = [("position", c.h1, pi_position), ("velocity", c.h2, pi_velocity)]
        self._reset_fn = pi_reset


class IndustrialCascade(CascadePI):
    """The industrial cascade of :class:`~adrcarm.control.config.IndustrialConfig`, a Controller:
    the PI cascade's records and compiled tasks (:func:`pi_position`, :func:`pi_velocity`) with
    the linear gains of :meth:`IndustrialConfig.as_pi` -- P position loop, PI velocity loop with
    conditional-integration anti-windup, velocity and current feedforward, the current filter.
    ``config`` is kept as given; the records are those of its PI form."""

    def __init__(self, config: IndustrialConfig, robot, reference, tick: float | None = None, u_ff=None):
        check_config_kind(config, "industrial")
        super().__init__(config.as_pi(), robot, reference, tick=tick, u_ff=u_ff)
        self.config = config
