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
        i = sat(u / b0 [+ u_ff])                                                     [A]

Eq. 38's ``u`` is read as an acceleration command and the current is ``u / b0`` with the same
``b0 = zeta k_m / J_m`` as the ADRC: with ``beta3 = 10000`` any other reading (a current per
motor rad/s) would ask for 10^4 A per rad/s.

Anti-windup of each integrator (``anti_windup``):

* ``"clamp"`` (conditional integration): the integrator does not move in a sample where the
  loop output is saturated and the error would drive it further into saturation;
* ``"none"``.

Back-calculation (``e_int += h (e + k_t (u_sat - u_raw) / beta_int)``) was tried and dropped: when
the P term alone exceeds the limit (a large speed error through ``beta3 fal(e3, 0.5, 1)``) it
drives the ``fal(e, 0.25)`` integrator to large values of the opposite sign (measured: e2 ~ -1.9e5
after 0.3 s of saturation), a windup of its own.

The saturation that matters for the velocity integrator is the current limit (``i_peak``); for the
position integrator the velocity-command limit.
"""

from __future__ import annotations

import numpy as np

from ..sim.controller import Task
from ._ops import FalGain, LimitFilter, clip_into
from .base import ControllerBase
from .config import PIConfig, vff_mode

__all__ = ["CascadePI"]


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
    Tasks ``"position"`` (h1, first) and ``"velocity"`` (h2). Probes: ``x1, x2`` (feedback used),
    ``e0, e2`` (integrator states), ``u1`` [motor rad/s], ``u_acc`` [motor rad/s^2], ``u_ff``,
    ``u`` [A], ``q_m``.
    """

    def __init__(self, config: PIConfig, robot, reference, tick: float | None = None, u_ff=None):
        tick = config.tick if tick is None else tick
        self._setup_common(config, robot, reference, tick, u_ff, config.h2)
        c = config
        n = self.n
        self.law0 = FalGain(c.beta0, c.int_alpha, c.fal_delta, n)
        self.law1 = FalGain(c.beta1, c.prop_alpha, c.fal_delta, n)
        self.law2 = FalGain(c.beta2, c.int_alpha, c.fal_delta, n)
        self.law3 = FalGain(c.beta3, c.prop_alpha, c.fal_delta, n)
        self.has_i1 = bool(np.any(c.beta0 > 0))
        self.has_i2 = bool(np.any(c.beta2 > 0))
        self.lim1 = LimitFilter(self.v_max, c.u1_filter_hz, c.h1, n)
        self.lim2 = LimitFilter(self.i_max, c.u_filter_hz, c.h2, n)
        self.vff_mode = vff_mode(c.velocity_feedforward)
        self._nv_max = -self.v_max
        self.ff_on = c.feedforward != "off"
        self.aw = c.anti_windup
        self._h1 = np.full(n, c.h1)
        self._h2 = np.full(n, c.h2)
        self.x1 = self.y_pos            # views: the feedback of this tick
        self.x2 = self.y_vel
        self.e0, self.e1, self.e2, self.e3 = (np.zeros(n) for _ in range(4))
        self.u1, self.u1_fb, self.u_acc, self.u_ff = (np.zeros(n) for _ in range(4))
        self.u = self.lim2.y
        self._t, self._p, self._raw = np.zeros(n), np.zeros(n), np.zeros(n)
        # what the velocity task's clip of u1_fb + eta qd_ref cut off (vff "velocity"): the
        # position integrator must see it too, or e0 winds up while u1 sits at its limit
        self._v_excess = np.zeros(n)
        self._probes = {"x1": self.x1, "x2": self.x2, "e0": self.e0, "e2": self.e2,
                        "u1": self.u1, "u_acc": self.u_acc, "u_ff": self.u_ff, "u": self.u,
                        "q_m": self.q_m}
        self._tasks = [Task("position", c.h1, self._position), Task("velocity", c.h2, self._velocity)]

    def reset(self, y_motor0) -> None:
        """Start at rest at ``y_motor0``: integrators zero, ``u1 = 0``, current = ``u_ff[0]``."""
        self._reset_common(y_motor0)
        for a in (self.e0, self.e1, self.e2, self.e3, self.u1, self.u1_fb, self.u_acc):
            a[:] = 0.0
        self.lim1.reset(np.zeros(self.n))
        self.u_ff[:] = self.u_ff_table[0] if self.ff_on else 0.0
        self.lim2.reset(self.u_ff)

    def _integrate(self, e_int, e, h, raw, sat, has):
        """Advance an integrator after the output ``raw`` was limited to ``sat``."""
        if not has:
            return
        t = self._p
        if self.aw == "clamp":
            # integrate unless saturated (raw != sat) and e pushes the same way as the excess
            np.subtract(raw, sat, t)
            np.multiply(t, e, t)
            mask = t <= 0.0             # not saturated (0) or the error pulls back (< 0)
            np.multiply(e, h, t)
            np.multiply(t, mask, t)
            np.add(e_int, t, e_int)
        else:
            np.multiply(e, h, t)
            np.add(e_int, t, e_int)

    def _position(self, k, t, y):
        """Eq. 37 at tick k (period h1)."""
        self._position_inputs(k, y)
        np.subtract(self.q_m, self.x1, self.e1)          # e1 = q_m - x1
        raw, tmp = self._raw, self._t
        self.law1(self.e1, raw)                          # beta1 fal(e1, 0.5, 1)
        if self.has_i1:
            self.law0(self.e0, tmp)                      # beta0 fal(e0, 0.25, 1)
            np.add(raw, tmp, raw)
        if self.vff_mode == "position":
            np.add(raw, self.qd_m, raw)
        self.u1_fb[:] = self.lim1(raw)
        if self.vff_mode != "velocity":
            self.u1[:] = self.u1_fb
        elif self.has_i1:
            np.add(raw, self._v_excess, raw)   # the total excess over the limits of u1
        self._integrate(self.e0, self.e1, self._h1, raw, self.lim1.clipped, self.has_i1)

    def _velocity(self, k, t, y):
        """Eq. 38 at tick k (period h2); current = u / b0 (+ u_ff)."""
        kr = self._sample(k, y)
        if self.vff_mode == "velocity":                  # u1 = sat(u1_fb + eta qd_ref(t_k))
            u1 = self.u1
            np.add(self.u1_fb, self.qdm_ref[kr] if self.td_ref is None else self.qd_m, u1)
            if self.has_i1:
                self._v_excess[:] = u1
            clip_into(u1, self._nv_max, self.v_max, u1)
            if self.has_i1:
                np.subtract(self._v_excess, u1, self._v_excess)
        np.subtract(self.u1, self.x2, self.e3)           # e3 = u1 - x2
        acc, tmp = self.u_acc, self._t
        self.law3(self.e3, acc)                          # beta3 fal(e3, 0.5, 1)
        if self.has_i2:
            self.law2(self.e2, tmp)                      # beta2 fal(e2, 0.25, 1)
            np.add(acc, tmp, acc)
        raw = self._raw
        np.multiply(acc, self.inv_b0, raw)               # i = u / b0
        if self.ff_on:
            self.u_ff[:] = self.u_ff_table[kr]
            np.add(raw, self.u_ff, raw)
        self.lim2(raw)
        self._integrate(self.e2, self.e3, self._h2, raw, self.lim2.clipped, self.has_i2)
