"""The frequency response measured on the full nonlinear simulation, as a drive tuner measures it.

A stepped sine is added to one joint's current command by :class:`Excitation`, a
:class:`~adrcarm.sim.Controller` that wraps the real controller (its tasks run unchanged; only the
command the simulator reads gets the excitation added). The arm holds its pose: every joint runs
its controller against a constant reference, the measured joint is excited.

Each frequency is held for ``settle`` whole periods (the transient dies) and then ``periods``
whole periods; the response is the DFT bin of the excitation frequency over exactly those periods
(``numpy.fft.rfft`` of a window of a whole number of periods, so the bin is exact and no window is
needed). With ``e = u + d`` the current the plant receives and ``u`` the controller's own
output, the loop broken at the current command is ``L = -U / E``, the sensitivity ``S = E / D``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..plant import Plant, PlantConfig, SensorConfig
from ..sim import SimOptions, simulate
from ..sim.controller import Task
from ..tick import TICK
from .diagnosis import diagnose
from ..traj import JointReference

__all__ = ["Excitation", "SteppedSine", "stepped_sine", "measure_loop", "MeasuredResponse"]


class Excitation:
    """A Controller that adds ``d[k]`` to joint ``joint``'s current command of ``inner``.

    ``d`` is a table over ticks (held at 0 past its end). Probes: the inner controller's, plus
    ``u_ctrl`` (the inner command before the excitation) and ``excitation`` (``d`` of this tick).
    """

    def __init__(self, inner, joint: int, d, tick: float):
        self.inner = inner
        self.n = inner.n
        self.joint = int(joint)
        self.d = np.asarray(d, float)
        self.tick = float(tick)
        self._k = 0
        self._u = np.zeros(self.n)
        self._uc = np.zeros(self.n)
        self._dk = np.zeros(self.n)

    def tasks(self) -> list:
        # the inner tasks unchanged, then one at the tick that notes which tick this is
        return list(self.inner.tasks()) + [Task("excitation", self.tick, self._at)]

    def _at(self, k, t, y):
        self._k = k

    def reset(self, y_motor0) -> None:
        self.inner.reset(y_motor0)
        self._k = 0

    @property
    def command(self) -> np.ndarray:
        self._uc[:] = self.inner.command
        self._dk[:] = 0.0
        if self._k < len(self.d):
            self._dk[self.joint] = self.d[self._k]
        np.add(self._uc, self._dk, self._u)
        return self._u

    def probes(self) -> dict:
        p = dict(self.inner.probes())
        p["u_ctrl"] = self._uc
        p["excitation"] = self._dk
        return p


@dataclass(frozen=True)
class SteppedSine:
    """A stepped-sine table: frequency ``i`` occupies ticks ``[start[i], start[i] + length[i])``, of
    which the last ``periods[i] * period_ticks[i]`` are measured."""

    d: np.ndarray              # (n_ticks,) excitation [A]
    omega: np.ndarray          # rad/s (exact: whole number of ticks per period)
    period_ticks: np.ndarray
    start: np.ndarray          # first measured tick of each frequency
    periods: np.ndarray        # measured periods of each frequency
    tick: float


def stepped_sine(omega, amplitude: float, tick: float = TICK, periods: int = 4, settle: float = 0.06,
                 settle_periods: int = 2, lead: float = 0.02, frame: int = 10) -> SteppedSine:
    """Frequencies rounded to a whole number of ticks per period; each held ``max(settle,
    settle_periods periods)`` before the measured periods; ``lead`` s of rest first.

    The measured window is at least ``periods`` periods and a whole number of ``frame`` ticks (the
    2 ms task's frame), so the aliases ``w + 2 pi k / (frame tick)`` of a multi-rate loop fall on
    other DFT bins than ``w``."""
    P = np.maximum(3, np.round(2 * np.pi / (np.asarray(omega, float) * tick)).astype(int))
    # long periods are rounded to whole frames (a frequency error below 1/(2 * periods)) so that a
    # few periods already fill whole frames
    P = np.where(P >= 2 * frame, np.round(P / frame).astype(int) * frame, P)
    P = np.unique(P)[::-1]
    chunks = [np.zeros(int(round(lead / tick)))]
    starts, counts = [], []
    pos = len(chunks[0])
    for p in P:
        c = periods
        while (c * p) % frame:
            c += 1
        counts.append(c)
        n_settle = p * max(settle_periods, int(np.ceil(settle / (p * tick))))
        n = n_settle + c * p
        k = np.arange(n)
        chunks.append(amplitude * np.sin(2 * np.pi * k / p))
        starts.append(pos + n_settle)
        pos += n
    return SteppedSine(np.concatenate(chunks), 2 * np.pi / (P * tick), P, np.array(starts),
                       np.array(counts), tick)


def _bins(x, sig: SteppedSine) -> np.ndarray:
    out = np.empty(len(sig.omega), complex)
    for i, (p, s, c) in enumerate(zip(sig.period_ticks, sig.start, sig.periods)):
        seg = x[s:s + c * p]
        out[i] = np.fft.rfft(seg)[c]
    return out


@dataclass(frozen=True)
class MeasuredResponse:
    """Measured loop at the current command of one joint: ``L = -U/E``, ``S = E/D``."""

    omega: np.ndarray
    L: np.ndarray
    S: np.ndarray
    joint: int
    amplitude: float
    wall_time_s: float


def measure_loop(robot, controller_factory, joint: int, omega, *, amplitude: float = 0.2,
                 plant_config: PlantConfig | None = None, q0=None, tick: float = TICK,
                 periods: int = 4, settle: float = 0.06) -> MeasuredResponse:
    """Measure joint ``joint``'s loop at the current command on the nonlinear simulated arm.

    ``controller_factory(reference)`` builds the controller for a hold reference at ``q0``
    (default the robot's ``q_home``); ``plant_config`` defaults to the elastic arm with its
    current loop and the one-tick command delay, an ideal encoder, no friction (Coulomb friction at
    a standstill has no linear model: docs/analysis.md).
    """
    import time

    q0 = np.asarray(robot.q_home if q0 is None else q0, float)
    sig = stepped_sine(omega, amplitude, tick, periods, settle)
    duration = (len(sig.d) - 1) * tick
    ref = JointReference.hold(q0, duration, tick)
    if plant_config is None:
        plant_config = PlantConfig(elastic=None, current_loop=True, friction=False,
                                   sensors=SensorConfig(quantize=False), command_delay_ticks=1)
    plant = Plant(robot, plant_config)
    ctrl = Excitation(controller_factory(ref), joint, sig.d, tick)
    t0 = time.perf_counter()
    res = simulate(plant, ctrl, ref, options=SimOptions(dt=tick), diagnose=diagnose)
    wall = time.perf_counter() - t0
    u = res["ctrl.u_ctrl"][:, joint]
    d = res["ctrl.excitation"][:, joint]
    U, D = _bins(u, sig), _bins(d, sig)
    E = U + D
    return MeasuredResponse(sig.omega, -U / E, E / D, int(joint), float(amplitude), wall)
