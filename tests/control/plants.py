"""Small reference plants and a fake nominal robot for the controller tests (written here, not
produced by the library)."""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from numba import njit

from adrcarm.sim import SimOptions, simulate


@dataclass(frozen=True)
class FakeDrives:
    k_m: np.ndarray
    eta: np.ndarray
    J_m: np.ndarray
    i_peak: np.ndarray


class FakeRobot:
    """A nominal 'robot' of n decoupled motors: tau_joint = eta^2 J qdd + eta^2 c qd (+ g)."""

    def __init__(self, n=1, k_m=0.354, eta=100.0, J_m=1.3e-4, i_peak=20.0, qd_max=5.0,
                 J_extra=0.0, g=0.0):
        v = lambda x: np.full(n, float(x))
        self.n = n
        self.drives = FakeDrives(v(k_m), v(eta), v(J_m), v(i_peak))
        self.qd_max = v(qd_max)
        self.q_home = np.zeros(n)
        self.J_extra = v(J_extra)          # extra motor-side inertia known to the model
        self.g = v(g)                      # constant joint-side gravity torque [N m]

    def inverse_dynamics(self, q, qd, qdd):
        d = self.drives
        return d.eta**2 * (d.J_m + self.J_extra) * qdd + self.g

    def gravity(self, q):
        return self.g.copy()

    def mass_matrix(self, q):
        d = self.drives
        return np.diag(d.eta**2 * (d.J_m + self.J_extra))


MotorModel = namedtuple("MotorModel", "J k_m eta wc substeps quantum")
MotorState = namedtuple("MotorState", "q qd i")


@njit
def _measure(model, state, noise, y):
    for j in range(y.size):
        v = state.q[j] + noise[j]
        y[j] = np.round(v / model.quantum) * model.quantum if model.quantum > 0 else v


@njit
def _peek(model, state, y):
    _measure(model, state, np.zeros(y.size), y)


@njit
def _step(model, state, i_cmd, tau_motor, cur_noise, dt):
    n = i_cmd.size
    if model.wc[0] <= 0.0:           # ideal current: exact ZOH of J q'' = k_m i - tau
        for j in range(n):
            a = (model.k_m[j] * i_cmd[j] - tau_motor[j]) / model.J[j]
            state.q[j] = state.q[j] + state.qd[j] * dt + 0.5 * a * dt * dt
            state.qd[j] = state.qd[j] + a * dt
            state.i[j] = i_cmd[j]
        return
    h = dt / model.substeps
    for _ in range(model.substeps):
        for j in range(n):
            state.i[j] = state.i[j] + (1.0 - np.exp(-model.wc[j] * h)) * (i_cmd[j] - state.i[j])
            a = (model.k_m[j] * state.i[j] - tau_motor[j]) / model.J[j]
            state.q[j] = state.q[j] + state.qd[j] * h + 0.5 * a * h * h
            state.qd[j] = state.qd[j] + a * h


@njit
def _record(model, state, y, i_cmd, tau_motor, out):
    for j in range(y.size):
        out[0, j] = state.q[j] / model.eta[j]
        out[1, j] = state.qd[j] / model.eta[j]
        out[2, j] = state.q[j]
        out[3, j] = state.qd[j]
        out[4, j] = y[j]
        out[5, j] = i_cmd[j]
        out[6, j] = state.i[j]
        out[7, j] = tau_motor[j]


@njit
def _check(model, state, q_ref, speed_limit, max_error):
    for j in range(q_ref.size):
        if not (np.isfinite(state.q[j]) and np.isfinite(state.qd[j])):
            return 1, j
    for j in range(q_ref.size):
        if abs(state.qd[j] / model.eta[j]) > speed_limit[j]:
            return 2, j
    for j in range(q_ref.size):
        if abs(state.q[j] / model.eta[j] - q_ref[j]) > max_error:
            return 3, j
    return 0, -1


MOTOR_KERNELS = SimpleNamespace(measure=_measure, peek=_peek, step=_step, record=_record,
                                check=_check)


class MotorPlant:
    """J q'' = k_m i_act - tau_load_motor (motor side), exact ZOH over each tick; optional
    first-order current loop ``i_act' = wc (i_cmd - i_act)`` integrated in fine substeps.

    A plant of the simulator's protocol (model, state, compiled kernels) written here, not by the
    library. Joint side = motor side / eta; ``load(t)`` is the motor-side load torque [N m].
    """

    SIGNALS = ("q", "qd", "q_motor", "qd_motor", "y_motor", "i_cmd", "i", "tau_load")
    kernels = MOTOR_KERNELS

    def __init__(self, n=1, J=1.3e-4, k_m=0.354, wc=None, substeps=20, quantum=0.0, eta=100.0,
                 load=None, qd_max=5.0):
        self.n = n
        v = lambda x: np.full(n, float(x))
        self.model = MotorModel(v(J), v(k_m), v(eta), v(0.0 if wc is None else wc), int(substeps),
                                float(quantum))
        self.speed_limit = v(qd_max)
        self.load = load
        self.state = MotorState(np.zeros(n), np.zeros(n), np.zeros(n))

    def reset(self, q0):
        self.state.q[:] = np.asarray(q0, float) * self.model.eta
        self.state.qd[:] = 0.0
        self.state.i[:] = 0.0

    def draw_noise(self, N):
        return np.zeros((N, self.n)), np.zeros((N, self.n))

    def load_table(self, times):
        if self.load is None:
            return np.zeros((len(times), self.n))
        return np.array([np.broadcast_to(self.load(t), (self.n,)) for t in times], dtype=float)

    def resolved_config(self):
        return {"plant": "motor"}

    def describe(self):
        return {"name": "motor", "source": "", "eta": self.model.eta.tolist()}


def run(ctrl, plant, N, dt=2e-4, tau_motor=None, engine="compiled"):
    """``simulate()`` for N ticks of the controller's own reference; returns the motor angle,
    motor speed, command and probe logs ``(Q, V, U, P)`` (the contract's tick order). The runaway
    checks are off: some tests drive the motor far on purpose."""
    if tau_motor is not None:
        plant.load = tau_motor
    res = simulate(plant, ctrl, ctrl.reference, duration=(N - 1) * dt,
                   options=SimOptions(dt=dt, max_speed_factor=np.inf, max_position_error=np.inf),
                   engine=engine)
    P = {k[len("ctrl."):]: v for k, v in res.signals.items() if k.startswith("ctrl.")}
    return res["q_motor"], res["qd_motor"], res["i_cmd"], P
