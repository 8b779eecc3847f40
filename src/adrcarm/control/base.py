"""Pieces shared by the controllers: nominal-model quantities, the parameter and state records,
the feedback of a tick (TD, Eq. 18/36) and the reference, compiled.

A controller is a **parameter record** (a ``namedtuple`` of arrays and scalars, frozen for the
run) plus a **state record** (a ``namedtuple`` of arrays, changed in place) and compiled tasks
``task(params, state, k, y)``. Every state record has ``probes`` (P, n), whose rows are the
probe signals (views named in the record, e.g. ``state.u``), and ``u``, the command [A]. The
Python objects (:class:`ControllerBase` subclasses) only build the records and serve the
``Controller`` protocol; both engines call the same compiled tasks.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from .._infra.jit import njit
from ..errors import ConfigError
from ..sim.controller import CompiledController, Task
from .feedforward import feedforward_current
from .primitives import td_step

__all__ = ["nominal_b0", "ControllerBase", "COMMON_PARAMS", "COMMON_STATE", "record_types"]

#: velocity feedback kinds (``feedback_velocity``)
FB_VEL_TD, FB_VEL_DIFFERENCE, FB_VEL_NONE = 0, 1, 2

#: fields every controller's parameter record starts with
COMMON_PARAMS = ("N", "h0", "td_r", "td_ref_r", "use_td", "fb_pos_td", "fb_vel", "td_ref_on",
                 "inv_h_fast", "qm_ref", "qdm_ref", "qddm_ref", "u_ff_table", "b0", "inv_b0",
                 "i_max")
#: fields every controller's state record starts with (``q_m``, ``u`` are rows of ``probes``)
COMMON_STATE = ("td", "tdr", "y_pos", "y_vel", "y_prev", "k_done", "probes", "u", "q_m", "qd_m")


def record_types(name: str, params: tuple, state: tuple, module: str):
    """The ``(<name>Params, <name>State)`` namedtuple classes of a controller (common fields then
    its own), to be bound to those names in ``module`` (so that they pickle, for the disk cache)."""
    return (namedtuple(name + "Params", COMMON_PARAMS + tuple(params), module=module),
            namedtuple(name + "State", COMMON_STATE + tuple(state), module=module))


def nominal_b0(robot, zeta, inertia: str = "rotor") -> np.ndarray:
    """``b0 = zeta k_m / J`` [motor rad/s^2 per A] (Eq. 13) from the **nominal** robot.

    ``inertia="rotor"``: ``J = J_m`` (Eq. 13). ``"rotor+link"``: ``J = M_ii(q_home) / eta^2``,
    the diagonal of the nominal mass matrix (with the rotor's armature ``eta^2 J_m``) seen at the
    motor in the home posture. Either way the rotor is ``J_m`` alone: the inertia the motor drives
    besides it (``drives.J_extra``) is never part of ``b0``.
    """
    d = robot.drives
    if inertia == "rotor":
        J = np.asarray(d.J_m, float)
    elif inertia == "rotor+link":
        eta = np.asarray(d.eta, float)
        M_ii = np.diag(robot.mass_matrix(np.asarray(robot.q_home, float)))
        J_extra = getattr(d, "J_extra", None)   # a drives record without it has none
        if J_extra is not None:
            M_ii = M_ii - eta**2 * np.asarray(J_extra, float)
        J = M_ii / eta ** 2
    else:
        raise ConfigError(None, "b0_inertia", inertia, "'rotor' or 'rotor+link'")
    return np.asarray(zeta, float) * np.asarray(d.k_m, float) / J


# ---------------------------------------------------------------------------- compiled
@njit(refcount=False)
def reset_feedback(p, s, y0):
    """Start the feedback at the encoder value ``y0``: TD at ``(y0, 0)``, the command TD (if on)
    at the first reference sample, the reference of tick 0."""
    td, tdr, qm_ref, qdm_ref = s.td, s.tdr, p.qm_ref, p.qdm_ref
    y_prev, y_pos, y_vel, q_m = s.y_prev, s.y_pos, s.y_vel, s.q_m
    qd_m = s.qd_m
    n = y0.size
    for j in range(n):
        td[0, j] = y0[j]
        td[1, j] = 0.0
        tdr[0, j] = qm_ref[0, j]
        tdr[1, j] = qdm_ref[0, j]
        y_prev[j] = y0[j]
        y_pos[j] = y0[j]
        y_vel[j] = 0.0
        q_m[j] = qm_ref[0, j]
        qd_m[j] = qdm_ref[0, j]
    s.k_done[0] = -1


@njit(refcount=False)
def sample_feedback(p, s, k, y):
    """Feedback of tick ``k``, once per tick whichever task runs first (TD step of Eq. 18 on the
    encoder, velocity feedback, the command TD). Returns the reference row index ``kr``.

    Velocity feedback ``y_vel``: the TD's ``x2`` (Eq. 18/36) or the backward difference
    ``(y_k - y_{k-1}) / h`` (the velocity at ``t_{k-1/2}``). The arranged reference (command TD)
    is read at the same instant as the feedback: ``q_m = r1 + h0 r2``, ``qd_m = r2``.
    """
    h0, inv_h_fast = p.h0, p.inv_h_fast
    y_vel, td, q_m, qd_m = s.y_vel, s.td, s.q_m, s.qd_m
    tdr, y_prev = s.tdr, s.y_prev
    kr = k if k < p.N else p.N - 1
    if k == s.k_done[0]:
        return kr
    s.k_done[0] = k
    n = y.size
    if p.use_td:
        td_step(td[0], td[1], y, p.td_r, h0)
    if p.fb_vel == FB_VEL_TD:
        for j in range(n):
            y_vel[j] = td[1, j]
    elif p.fb_vel == FB_VEL_DIFFERENCE:
        for j in range(n):
            y_vel[j] = (y[j] - y_prev[j]) * inv_h_fast
            y_prev[j] = y[j]
    if p.td_ref_on:
        td_step(tdr[0], tdr[1], p.qm_ref[kr], p.td_ref_r, h0)
        for j in range(n):
            q_m[j] = tdr[1, j] * h0 + tdr[0, j]
            qd_m[j] = tdr[1, j]
    return kr


@njit(refcount=False)
def position_inputs(p, s, k, y):
    """Sample tick ``k`` (if not yet) and set the position feedback ``y_pos`` and the reference
    ``q_m, qd_m`` of instant ``t_k``. Returns ``kr``.

    With TD position feedback: after Eq. 18 the TD's ``x1`` is the sample of ``t_{k-1}`` (linear
    zone of fhan); ``x1 + h0 x2`` is that of ``t_k``.
    """
    fb_pos_td, td_ref_on, h0 = p.fb_pos_td, p.td_ref_on, p.h0
    y_pos, q_m, qm_ref, qd_m = s.y_pos, s.q_m, p.qm_ref, s.qd_m
    qdm_ref, td = p.qdm_ref, s.td
    kr = sample_feedback(p, s, k, y)
    n = y.size
    for j in range(n):
        if fb_pos_td:
            y_pos[j] = td[1, j] * h0 + td[0, j]
        else:
            y_pos[j] = y[j]
        if not td_ref_on:
            q_m[j] = qm_ref[kr, j]
            qd_m[j] = qdm_ref[kr, j]
    return kr


# ---------------------------------------------------------------------------- Python side
class ControllerBase:
    """Builds the common part of the records and serves the ``Controller`` protocol.

    A subclass sets ``self.params``, ``self.state`` (its records), ``self._task_fns`` (a list of
    ``(name, period, compiled task)``), ``self._reset_fn`` and ``self.PROBES`` (names of the rows
    of ``state.probes``).
    """

    PROBES: tuple = ()

    def __getattr__(self, name):
        """The arrays of the state record read as attributes (``ctrl.u1``, ``ctrl.z22``)."""
        state = self.__dict__.get("state")
        if state is not None and name in state._fields:
            return getattr(state, name)
        raise AttributeError(f"{type(self).__name__!r} has no attribute {name!r}")

    # --- Controller protocol ---------------------------------------------------------------
    def tasks(self) -> list:
        p, s = self.params, self.state
        return [Task(name, period, _bind(fn, p, s)) for name, period, fn in self._task_fns]

    def reset(self, y_motor0) -> None:
        """Start at rest at the encoder value ``y_motor0`` (see the subclass)."""
        y0 = np.ascontiguousarray(np.broadcast_to(np.asarray(y_motor0, float), (self.n,)))
        self._reset_fn(self.params, self.state, y0)

    @property
    def command(self) -> np.ndarray:
        """Current command [A] ``(n,)``, held by the simulator until the next update."""
        return self.state.u

    def probes(self) -> dict[str, np.ndarray]:
        return {name: self.state.probes[i] for i, name in enumerate(self.PROBES)}

    def compiled(self) -> CompiledController:
        """The records and compiled tasks, for the compiled engine (the registered kinds' tasks
        given to its disk-cached loop first, however this controller's class was imported)."""
        from . import kinds

        kinds.resolve()
        return CompiledController(params=self.params, state=self.state,
                                  tasks=tuple(self._task_fns), reset=self._reset_fn,
                                  probe_names=tuple(self.PROBES))

    # --- building ---------------------------------------------------------------------------
    def _common(self, config, robot, reference, tick, u_ff, period_fast, with_velocity=True):
        """Check the inputs; return the common parameter fields (dict) and state arrays."""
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
        self.reference = reference
        self.tick = float(tick)
        d = robot.drives
        self.eta = np.asarray(d.eta, float).copy()
        qm_ref = np.ascontiguousarray(reference.q * self.eta)        # (N, n) motor rad (own arrays)
        qdm_ref = np.ascontiguousarray(reference.qd * self.eta)      # (N, n) motor rad/s
        qddm_ref = np.ascontiguousarray(reference.qdd * self.eta)    # (N, n) motor rad/s^2
        N = len(reference)
        if u_ff is None:
            u_ff = feedforward_current(robot, reference, config.feedforward)
        u_ff = np.array(u_ff, dtype=float)        # own, writable copy (a shared table may be read-only)
        if u_ff.shape != qm_ref.shape:
            raise ConfigError("u_ff", "shape", u_ff.shape, f"{qm_ref.shape} like the reference")
        b0 = nominal_b0(robot, config.zeta, config.b0_inertia)
        self.i_max = config.current_limit_scale * np.asarray(d.i_peak, float)
        if with_velocity:
            self.v_max = config.velocity_limit_scale * self.eta * np.asarray(robot.qd_max, float)
        fb_pos_td = config.feedback_position == "td"
        fb_vel = {"td": FB_VEL_TD, "difference": FB_VEL_DIFFERENCE, "none": FB_VEL_NONE}[
            getattr(config, "feedback_velocity", "td") if with_velocity else "none"]
        td_ref_on = bool(getattr(config, "td_reference", False))
        td_ref_r = getattr(config, "td_reference_r", config.td_r)
        for key, r in (("td_r", config.td_r), ("td_reference_r", td_ref_r)):
            if np.any(np.asarray(r) <= 0):
                raise ConfigError(config.source, key, np.asarray(r).tolist(), "a TD speed factor > 0")
        use_td = fb_pos_td or fb_vel == FB_VEL_TD
        common = dict(
            N=int(N), h0=float(config.h0), td_r=_arr(config.td_r, n), td_ref_r=_arr(td_ref_r, n),
            use_td=bool(use_td), fb_pos_td=bool(fb_pos_td), fb_vel=int(fb_vel),
            td_ref_on=td_ref_on, inv_h_fast=float(1.0 / period_fast), qm_ref=qm_ref,
            qdm_ref=qdm_ref, qddm_ref=qddm_ref, u_ff_table=u_ff, b0=_arr(b0, n),
            inv_b0=_arr(1.0 / b0, n), i_max=_arr(self.i_max, n))
        return common

    def _state(self, State, probes: tuple, own: dict):
        """A state record: ``probes`` rows named by ``probes`` (``u`` and ``q_m`` among them),
        the common arrays, and the subclass's ``own`` arrays (anything not given is a zero (n,)
        array)."""
        n = self.n
        self.PROBES = tuple(probes)
        P = np.zeros((len(probes), n))
        rows = {name: P[i] for i, name in enumerate(probes)}
        fields = {}
        for f in State._fields:
            if f == "probes":
                fields[f] = P
            elif f in rows:
                fields[f] = rows[f]
            elif f in own:
                fields[f] = own[f]
            elif f in ("td", "tdr"):
                fields[f] = np.zeros((2, n))
            elif f == "k_done":
                fields[f] = np.full(1, -1, dtype=np.int64)
            else:
                fields[f] = np.zeros(n)
        return State(**fields)


def current_filter_params(config) -> dict:
    """The parameter fields of the current-command filter: ``iq_filt`` (on), ``iq_coef``
    (``(n, 3, 5)`` biquads at h2, :func:`adrcarm.control.config.current_filter`)."""
    from .config import current_filter

    on, coef = current_filter(config)
    return {"iq_filt": on, "iq_coef": np.ascontiguousarray(coef)}


def current_filter_state(n: int) -> np.ndarray:
    """The sections' states of the current-command filter, ``(n, 3, 2)``."""
    from .primitives import FILTER_SECTIONS

    return np.zeros((n, FILTER_SECTIONS, 2))


def _arr(x, n) -> np.ndarray:
    """An own, writable (n,) float copy (so every run's record has the same numba type)."""
    return np.array(np.broadcast_to(np.asarray(x, dtype=float), (n,)))


def _bind(fn, p, s):
    def update(k, t, y):
        fn(p, s, k, y)
    update.__name__ = getattr(fn, "__name__", "task")
    return update
