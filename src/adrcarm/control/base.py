"""Pieces shared by the controllers: nominal-model quantities, reference tables, feedback."""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .feedforward import feedforward_current
from .primitives import TrackingDifferentiator

__all__ = ["nominal_b0", "ControllerBase"]


def nominal_b0(robot, zeta, inertia: str = "rotor") -> np.ndarray:
    """``b0 = zeta k_m / J`` [motor rad/s^2 per A] (Eq. 13) from the **nominal** robot.

    ``inertia="rotor"``: ``J = J_m`` (Eq. 13). ``"rotor+link"``: ``J = M_ii(q_home) / eta^2``,
    the diagonal of the nominal mass matrix (with armature) seen at the motor in the home posture.
    """
    d = robot.drives
    if inertia == "rotor":
        J = np.asarray(d.J_m, float)
    elif inertia == "rotor+link":
        J = np.diag(robot.mass_matrix(np.asarray(robot.q_home, float))) / np.asarray(d.eta, float) ** 2
    else:
        raise ConfigError(None, "b0_inertia", inertia, "'rotor' or 'rotor+link'")
    return np.asarray(zeta, float) * np.asarray(d.k_m, float) / J


class ControllerBase:
    """Reference tables in motor units, u_ff table, feedback TD (Eq. 18/36), tick bookkeeping.

    The feedback is sampled once per tick of the fastest loop (``_sample``), whichever task runs
    first in that tick; every task of the tick then sees the same values.
    """

    # --- Controller protocol: a subclass sets self._tasks, self.u (the held command, a view of
    # its output limiter) and self._probes (views of preallocated arrays) -----------------------
    def tasks(self) -> list:
        return list(self._tasks)

    @property
    def command(self) -> np.ndarray:
        """Current command [A] ``(n,)``, held by the simulator until the next update."""
        return self.u

    def probes(self) -> dict[str, np.ndarray]:
        return self._probes

    def _setup_common(self, config, robot, reference, tick, u_ff, period_fast, with_velocity=True):
        if reference.n != config.n:
            raise ConfigError("reference", "q", reference.q.shape, f"(N, {config.n}) references")
        if robot.n != config.n:
            raise ConfigError("robot", "n", robot.n, f"{config.n} joints as the controller config")
        if abs(tick - config.tick) > 1e-15:
            raise ConfigError(config.source, "tick", tick, f"the tick the config was checked with "
                                                          f"({config.tick:g} s)")
        if len(reference) > 1 and abs(reference.dt - tick) > 1e-12:
            raise ConfigError("reference", "dt", reference.dt, f"the simulator tick {tick:g} s")
        n = self.n = config.n
        self.config = config
        self.robot = robot
        self.tick = float(tick)
        d = robot.drives
        self.eta = np.asarray(d.eta, float).copy()
        self.qm_ref = np.ascontiguousarray(reference.q * self.eta)        # (N, n) motor rad
        self.qdm_ref = np.ascontiguousarray(reference.qd * self.eta)      # (N, n) motor rad/s
        self.qddm_ref = np.ascontiguousarray(reference.qdd * self.eta)    # (N, n) motor rad/s^2
        self.N = len(reference)
        if u_ff is None:
            u_ff = feedforward_current(robot, reference, config.feedforward)
        u_ff = np.ascontiguousarray(np.asarray(u_ff, float))
        if u_ff.shape != self.qm_ref.shape:
            raise ConfigError("u_ff", "shape", u_ff.shape, f"{self.qm_ref.shape} like the reference")
        self.u_ff_table = u_ff
        self.b0 = nominal_b0(robot, config.zeta, config.b0_inertia)
        self.inv_b0 = 1.0 / self.b0
        self.i_max = config.current_limit_scale * np.asarray(d.i_peak, float)
        if with_velocity:
            self.v_max = config.velocity_limit_scale * self.eta * np.asarray(robot.qd_max, float)
        self.h_fast = float(period_fast)
        self.fb_pos_td = config.feedback_position == "td"
        self.fb_vel = getattr(config, "feedback_velocity", "td")
        self.td = TrackingDifferentiator(config.td_r, config.h0, n)
        self.use_td = self.fb_pos_td or self.fb_vel == "td"
        self.td_ref = None
        if getattr(config, "td_reference", False):
            self.td_ref = TrackingDifferentiator(config.td_reference_r, config.h0, n)
        self.y_pos = np.zeros(n)        # position feedback of this tick [motor rad], instant t_k
        # velocity feedback of this tick [motor rad/s]: the TD's x2 itself, or a difference
        self.y_vel = self.td.x2 if self.fb_vel == "td" else np.zeros(n)
        self._y_prev = np.zeros(n)
        self._inv_h = np.full(n, 1.0 / self.h_fast)
        self._h0 = np.full(n, config.h0)
        self.q_m = np.zeros(n)          # reference used at this tick [motor rad]
        self.qd_m = np.zeros(n)         # its derivative [motor rad/s]
        self._k_done = -1

    def _reset_common(self, y0):
        y0 = np.asarray(y0, float)
        self.td.reset(y0, 0.0)
        if self.td_ref is not None:
            self.td_ref.reset(self.qm_ref[0], self.qdm_ref[0])
        self._y_prev[:] = y0
        self.y_pos[:] = y0
        self.y_vel[:] = 0.0
        self.q_m[:] = self.qm_ref[0]
        self.qd_m[:] = self.qdm_ref[0]
        self._k_done = -1

    def _sample(self, k, y):
        """Feedback of tick ``k``, once per tick (TD step, velocity). Returns the table row index.

        ``y_vel`` is the velocity feedback (a view of the TD's x2, or the backward difference).
        The position feedback and the reference are only needed by the position loop:
        :meth:`_position_inputs`.
        """
        kr = k if k < self.N else self.N - 1
        if k == self._k_done:
            return kr
        self._k_done = k
        if self.use_td:
            self.td.update(y)
        if self.fb_vel == "difference":  # backward difference, the velocity at t_{k-1/2}
            np.subtract(y, self._y_prev, self.y_vel)
            np.multiply(self.y_vel, self._inv_h, self.y_vel)
            self._y_prev[:] = y
        if self.td_ref is not None:      # arranging the transition runs every h0
            r1, r2 = self.td_ref.update(self.qm_ref[kr])
            np.multiply(r2, self._h0, self.q_m)      # same instant convention as the feedback
            np.add(self.q_m, r1, self.q_m)
            self.qd_m[:] = r2
        return kr

    def _position_inputs(self, k, y):
        """Sample tick ``k`` (if not yet) and set ``y_pos`` (instant t_k) and ``q_m, qd_m``."""
        kr = self._sample(k, y)
        if self.fb_pos_td:
            # after Eq. 18 the TD's x1 is the sample of t_{k-1} (linear zone); x1 + h0 x2 is t_k
            np.multiply(self.td.x2, self._h0, self.y_pos)
            np.add(self.y_pos, self.td.x1, self.y_pos)
        else:
            self.y_pos[:] = y
        if self.td_ref is None:
            self.q_m[:] = self.qm_ref[kr]
            self.qd_m[:] = self.qdm_ref[kr]
        return kr
