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
        u = sat(u_i / b0 + u_ff(t_k))                    current command, limited (+ low-pass)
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

from ..sim.controller import Task
from ._ops import FalGain, LimitFilter, clip_into
from .base import ControllerBase
from .config import ADRC2Config, ADRCConfig, vff_mode
from .eso import DiscreteESO, EulerESO, bandwidth_gains

__all__ = ["CascadeADRC", "SecondOrderADRC"]


def _make_eso1(cfg: ADRCConfig, which: int):
    h = cfg.h1 if which == 1 else cfg.h2
    if cfg.eso == "nonlinear":
        if which == 1:
            b, a, d = [cfg.beta01, cfg.beta02], [1.0, cfg.eso1_alpha], [1.0, cfg.eso1_delta]
        else:
            b, a, d = [cfg.beta03, cfg.beta04], [1.0, cfg.eso2_alpha], [1.0, cfg.eso2_delta]
        return EulerESO(h, b, a, d, cfg.n)
    w = cfg.omega_o1 if which == 1 else cfg.omega_o2
    if cfg.eso == "linear_euler":
        return EulerESO(h, bandwidth_gains(w, 1), [1.0, 1.0], [1.0, 1.0], cfg.n)
    return DiscreteESO(h, w, 1, cfg.n)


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
    Tasks: ``"position"`` (period h1, listed first), ``"velocity"`` (period h2). Probes (``(n,)``
    views, updated in place): ``z11, z12`` (ESO1 estimates used by the law at the last position
    sample: instant t_k), ``z21, z22`` (ESO2, same convention), ``u1`` [motor rad/s], ``u_ff``,
    ``u`` [A], ``q_m`` [motor rad] (the reference used).
    """

    def __init__(self, config: ADRCConfig, robot, reference, tick: float | None = None, u_ff=None):
        tick = config.tick if tick is None else tick
        self._setup_common(config, robot, reference, tick, u_ff, config.h2)
        n = self.n
        c = config
        self.eso1 = _make_eso1(c, 1)
        self.eso2 = _make_eso1(c, 2)
        a = c.law_alpha if c.law == "nonlinear" else np.ones(n)
        self.law1 = FalGain(c.beta1, a, c.law_delta, n)
        self.law2 = FalGain(c.beta2, a, c.law_delta, n)
        self.lim1 = LimitFilter(self.v_max, c.u1_filter_hz, c.h1, n)
        self.lim2 = LimitFilter(self.i_max, c.u_filter_hz, c.h2, n)
        # velocity feedforward eta qd_ref: "velocity" = added in the velocity loop at every h2 (the
        # default), "position" = added to u1 at h1 and held, "off"
        self.vff_mode = vff_mode(c.velocity_feedforward)
        self._P = int(round(c.h1 / tick))  # rows of the reference table (one per tick) in h1
        self._inv_h1 = np.full(n, 1.0 / c.h1)
        self._nv_max = -self.v_max
        self.aligned = c.eso_timing == "aligned"
        # outer-loop anti-windup: while the current is limited the velocity loop cannot deliver
        # u1; ESO1 would integrate that shortfall into z12 (a windup through the cascade).
        # the rotor part of u_ff accelerates the rotor along the reference: tell ESO2 (see module doc)
        self.add_acc = bool(c.eso_reference_acceleration) and c.feedforward == "full"
        self.freeze = bool(c.eso1_freeze_on_saturation)
        if self.freeze:
            self.lim2.track = True
            self.eso1.use_live = True
        # signals (preallocated, probes are views)
        self.z11 = np.zeros(n)
        self.z12 = np.zeros(n)
        self.z21 = np.zeros(n)
        self.z22 = np.zeros(n)
        self.e1 = np.zeros(n)
        self.u_v = np.zeros(n)
        self.u1 = np.zeros(n)             # velocity command of the velocity loop [motor rad/s]
        self.u1_fb = np.zeros(n)          # its feedback part u_v - z12 (limited, filtered)
        self.u1_eso = np.zeros(n)         # ESO1's input: mean velocity command over h1
        self.e2 = np.zeros(n)
        self.u_a = np.zeros(n)
        self.u_i = np.zeros(n)
        self.u_ff = np.zeros(n)
        self.u = self.lim2.y              # the limited (filtered) current IS the command
        self._t = np.zeros(n)
        self._probes = {"z11": self.z11, "z12": self.z12, "z21": self.z21, "z22": self.z22,
                        "u1": self.u1, "u_ff": self.u_ff, "u": self.u, "q_m": self.q_m}
        self._tasks = [Task("position", c.h1, self._position), Task("velocity", c.h2, self._velocity)]
        self._zr1 = (self.eso1.z[0], self.eso1.z[1])
        self._zr2 = (self.eso2.z[0], self.eso2.z[1])

    # --- Controller protocol -------------------------------------------------------------
    def reset(self, y_motor0) -> None:
        """Start at rest at the encoder value ``y_motor0``: ESO1 at ``(y0, 0)``, ESO2 at ``(0, 0)``,
        ``u1 = 0``, ``u = u_ff[0]``."""
        self._reset_common(y_motor0)
        y0 = np.asarray(y_motor0, float)
        self.eso1.reset(y0, 0.0)
        self.eso2.reset(np.zeros(self.n), 0.0)
        for a in (self.z12, self.z21, self.z22, self.u1, self.u1_fb, self.u1_eso, self.u_i, self.e1,
                  self.e2):
            a[:] = 0.0
        self.z11[:] = y0
        self.lim1.reset(np.zeros(self.n))
        self.u_ff[:] = self.u_ff_table[0]
        self.lim2.reset(self.u_ff)
        self.lim2.saturated[:] = False

    # --- loops -----------------------------------------------------------------------------
    def _position(self, k, t, y):
        """Eq. 19 at tick k (period h1)."""
        kr = self._position_inputs(k, y)
        eso = self.eso1
        z1, z2 = self._zr1
        if self.freeze:                           # current limited since the last position sample
            np.logical_not(self.lim2.saturated, eso.live)
            self.lim2.saturated[:] = False
        if self.aligned:
            eso.correct(self.y_pos)               # e = z11 - y(t_k); z = estimate at t_k
        else:
            eso.update(self.y_pos, self.u1_eso)   # Eq. 19 order: previous u1, z -> t_{k+1}
        self.z11[:] = z1
        self.z12[:] = z2
        np.subtract(self.q_m, z1, self.e1)        # e1 = q_m - z11
        self.law1(self.e1, self.u_v)              # u_v = beta1 fal(e1, 0.5, 1)
        t_ = self._t
        np.subtract(self.u_v, z2, t_)             # u1 = u_v - z12 (+ velocity feedforward)
        if self.vff_mode == "position":           # eta qd_ref(t_k), held over h1
            np.add(t_, self.qd_m, t_)
            self.u1_fb[:] = self.lim1(t_)
            self.u1[:] = self.u1_fb
            self.u1_eso[:] = self.u1_fb
        elif self.vff_mode == "velocity":         # feedback part here, eta qd_ref added every h2
            self.u1_fb[:] = self.lim1(t_)
            # ESO1 input: the mean velocity command over [t_k, t_k + h1], exact for the reference
            if self.td_ref is None:
                kn = kr + self._P if kr + self._P < self.N else self.N - 1
                np.subtract(self.qm_ref[kn], self.qm_ref[kr], t_)
                np.multiply(t_, self._inv_h1, t_)
                np.add(t_, self.u1_fb, t_)
            else:                                 # arranged command: its TD speed
                np.add(self.qd_m, self.u1_fb, t_)
            clip_into(t_, self._nv_max, self.v_max, self.u1_eso)
        else:
            self.u1_fb[:] = self.lim1(t_)
            self.u1[:] = self.u1_fb
            self.u1_eso[:] = self.u1_fb
        if self.aligned:
            eso.predict(self.u1_eso)              # the u1 that acts over [t_k, t_k + h1]

    def _velocity(self, k, t, y):
        """Eq. 20 at tick k (period h2)."""
        kr = self._sample(k, y)
        eso = self.eso2
        z1, z2 = self._zr2
        self.u_ff[:] = self.u_ff_table[kr]
        if self.vff_mode == "velocity":           # u1 = sat(u1_fb + eta qd_ref(t_k))
            u1 = self.u1
            np.add(self.u1_fb, self.qdm_ref[kr] if self.td_ref is None else self.qd_m, u1)
            clip_into(u1, self._nv_max, self.v_max, u1)
        if self.aligned:
            eso.correct(self.y_vel)
        else:
            eso.update(self.y_vel, self.u_i)
        self.z21[:] = z1
        self.z22[:] = z2
        np.subtract(self.u1, z1, self.e2)         # e2 = u1 - z21
        self.law2(self.e2, self.u_a)              # u_a = beta2 fal(e2, 0.5, 1)
        t = self._t
        np.subtract(self.u_a, z2, t)              # u_i = u_a - z22
        np.multiply(t, self.inv_b0, t)            # u_m = u_i / b0
        np.add(t, self.u_ff, t)                   # u = u_m + u_ff
        u = self.lim2(t)                          # limited (and filtered) current (= self.u)
        np.subtract(u, self.u_ff, self.u_i)       # u_i applied = b0 (u - u_ff)
        np.multiply(self.u_i, self.b0, self.u_i)
        if self.add_acc:                          # observer input u_i + eta qdd_ref
            np.add(self.u_i, self.qddm_ref[kr], self._t)
            if self.aligned:
                eso.predict(self._t)
            else:
                self.u_i[:] = self._t             # the paper order feeds it at the next sample
        elif self.aligned:
            eso.predict(self.u_i)


class SecondOrderADRC(ControllerBase):
    """Second-order ADRC with current feedforward (Fig. 4): one loop from position to current.

    Per sample (period h)::

        e = z1 - y_k                               (3-state ESO, Eq. 30 with Eq. 32 gains)
        e1 = q_m - z1,  e2 = eta qd_ref - z2
        u0 = kp fal(e1, a1, d) + kd fal(e2, a2, d)     PD-type law (linear by default)
        u_i = u0 - z3,  u = sat(u_i / b0 + u_ff),  u_i <- b0 (u - u_ff)
        z <- Euler / exact step with input u_i

    Parameters are as :class:`CascadeADRC` with an :class:`ADRC2Config`. Task ``"position"`` at
    period h. Probes: ``z1, z2, z3, u_ff, u, q_m``.
    """

    def __init__(self, config: ADRC2Config, robot, reference, tick: float | None = None, u_ff=None):
        tick = config.tick if tick is None else tick
        self._setup_common(config, robot, reference, tick, u_ff, config.h, with_velocity=False)
        c = config
        n = self.n
        self.use_td = self.use_td and self.fb_pos_td
        self.fb_vel = "none"           # no velocity feedback is used; keep _sample cheap
        if c.eso == "nonlinear":
            self.eso = EulerESO(c.h, [c.beta01, c.beta02, c.beta03], [1.0, c.eso_alpha2, c.eso_alpha3],
                                [1.0, c.eso_delta, c.eso_delta], n)
        elif c.eso == "linear_euler":
            self.eso = EulerESO(c.h, bandwidth_gains(c.omega_o, 2), [1.0] * 3, [1.0] * 3, n)
        else:
            self.eso = DiscreteESO(c.h, c.omega_o, 2, n)
        if c.law == "nonlinear":
            a1, a2 = c.law_alpha1, c.law_alpha2
        else:
            a1 = a2 = np.ones(n)
        self.lawp = FalGain(c.kp, a1, c.law_delta, n)
        self.lawd = FalGain(c.kd, a2, c.law_delta, n)
        self.lim = LimitFilter(self.i_max, c.u_filter_hz, c.h, n)
        self.aligned = c.eso_timing == "aligned"
        self.add_acc = bool(c.eso_reference_acceleration) and c.feedforward == "full"
        self.z1, self.z2, self.z3 = np.zeros(n), np.zeros(n), np.zeros(n)
        self.e1, self.e2 = np.zeros(n), np.zeros(n)
        self.u0, self.u_i, self.u_ff = np.zeros(n), np.zeros(n), np.zeros(n)
        self.u = self.lim.y
        self._t = np.zeros(n)
        self._probes = {"z1": self.z1, "z2": self.z2, "z3": self.z3, "u_ff": self.u_ff, "u": self.u,
                        "q_m": self.q_m}
        self._tasks = [Task("position", c.h, self._update)]
        self._zr = tuple(self.eso.z[i] for i in range(3))

    def reset(self, y_motor0) -> None:
        self._reset_common(y_motor0)
        y0 = np.asarray(y_motor0, float)
        self.eso.reset(y0, 0.0, 0.0)
        for a in (self.z2, self.z3, self.u_i, self.e1, self.e2):
            a[:] = 0.0
        self.z1[:] = y0
        self.u_ff[:] = self.u_ff_table[0]
        self.lim.reset(self.u_ff)

    def _update(self, k, t, y):
        kr = self._position_inputs(k, y)
        z1, z2, z3 = self._zr
        self.u_ff[:] = self.u_ff_table[kr]
        if self.aligned:
            self.eso.correct(self.y_pos)
        else:
            self.eso.update(self.y_pos, self.u_i)
        self.z1[:] = z1
        self.z2[:] = z2
        self.z3[:] = z3
        np.subtract(self.q_m, z1, self.e1)
        np.subtract(self.qd_m, z2, self.e2)
        self.lawp(self.e1, self.u0)
        t = self._t
        self.lawd(self.e2, t)
        np.add(self.u0, t, self.u0)
        np.subtract(self.u0, z3, t)
        np.multiply(t, self.inv_b0, t)
        np.add(t, self.u_ff, t)
        u = self.lim(t)
        np.subtract(u, self.u_ff, self.u_i)
        np.multiply(self.u_i, self.b0, self.u_i)
        if self.add_acc:
            np.add(self.u_i, self.qddm_ref[kr], self._t)
            if self.aligned:
                self.eso.predict(self._t)
            else:
                self.u_i[:] = self._t
        elif self.aligned:
            self.eso.predict(self.u_i)
