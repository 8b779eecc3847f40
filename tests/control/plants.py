"""Small reference plants and a fake nominal robot for the controller tests (written here, not
produced by the library)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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


class MotorPlant:
    """J q'' = k_m i_act - tau_load_motor (motor side), exact ZOH over each tick; optional
    first-order current loop ``i_act' = wc (i_cmd - i_act)`` integrated in fine substeps."""

    def __init__(self, n=1, J=1.3e-4, k_m=0.354, wc=None, substeps=20, quantum=0.0):
        self.n = n
        self.J = np.full(n, float(J))
        self.k_m = np.full(n, float(k_m))
        self.wc = wc
        self.substeps = substeps
        self.quantum = quantum
        self.q = np.zeros(n)
        self.qd = np.zeros(n)
        self.i = np.zeros(n)

    def measure(self):
        if self.quantum > 0:
            return np.round(self.q / self.quantum) * self.quantum
        return self.q.copy()

    def step(self, i_cmd, tau_motor, dt):
        if self.wc is None:
            a = (self.k_m * i_cmd - tau_motor) / self.J
            self.q = self.q + self.qd * dt + 0.5 * a * dt * dt
            self.qd = self.qd + a * dt
            self.i = np.array(i_cmd, float)
            return
        h = dt / self.substeps
        for _ in range(self.substeps):
            self.i = self.i + (1 - np.exp(-self.wc * h)) * (i_cmd - self.i)
            a = (self.k_m * self.i - tau_motor) / self.J
            self.q = self.q + self.qd * h + 0.5 * a * h * h
            self.qd = self.qd + a * h


def run(ctrl, plant, N, dt=2e-4, tau_motor=None, y0=None):
    """The contract's tick order: sample, update tasks in order, hold, integrate. Returns logs."""
    tasks = [(int(round(tk.period / dt)), tk.update) for tk in ctrl.tasks()]
    ctrl.reset(plant.measure() if y0 is None else y0)
    Q = np.zeros((N, plant.n)); U = np.zeros((N, plant.n)); V = np.zeros((N, plant.n))
    P = {k: np.zeros((N, plant.n)) for k in ctrl.probes()}
    for k in range(N):
        y = plant.measure()
        for m, upd in tasks:
            if k % m == 0:
                upd(k, k * dt, y)
        u = np.array(ctrl.command, float)
        Q[k] = plant.q; V[k] = plant.qd; U[k] = u
        for name, val in ctrl.probes().items():
            P[name][k] = val
        tau = np.zeros(plant.n) if tau_motor is None else tau_motor(k * dt)
        plant.step(u, tau, dt)
    return Q, V, U, P
