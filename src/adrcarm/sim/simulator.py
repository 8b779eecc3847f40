"""Multi-rate sampled-data simulation: an integer-tick scheduler around the continuous plant.

The order of a tick is a contract (docs/architecture.md, tested in tests/sim):

1. **sample** -- the encoder reads the plant at ``t_k`` (noise, quantisation, delay);
2. **update** -- each task with ``k % ticks_per_period == 0`` runs, in the controller's list order,
   all with the same sample;
3. **hold** -- the controller's current command is read once and held (zero-order hold);
4. **integrate** -- the plant advances to ``t_{k+1}`` with the command held;
5. **record** -- the sample, the command and the state at ``t_k`` are stored; a non-finite or
   runaway state stops the run with :class:`~adrcarm.errors.SimulationDiverged`.

Controllers never run inside the integrator.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import ConfigError, SimulationDiverged
from ._check import NONFINITE, OK, TOO_FAST, state_status
from .controller import Controller
from .result import SimResult

#: signals recorded from the plant every recorded tick
PLANT_SIGNALS = ("q", "qd", "q_motor", "qd_motor", "y_motor", "i_cmd", "i", "tau_load")


@dataclass(frozen=True)
class SimOptions:
    """Simulator options.

    Attributes
    ----------
    dt : the base tick = sampling period [s] (the paper: 200 us).
    record_every : record one tick in this many (1: all).
    max_speed_factor : a joint faster than this many times its speed limit is a runaway.
    max_position_error : a joint further than this [rad] from its reference is a runaway.
    """

    dt: float = 2e-4
    record_every: int = 1
    max_speed_factor: float = 10.0
    max_position_error: float = 1.0


def ticks_per_period(period: float, dt: float, name: str) -> int:
    """The integer number of ticks of a task period, or a clear error."""
    m = period / dt
    k = int(round(m))
    if k < 1 or abs(m - k) > 1e-9 * max(1.0, m):
        raise ConfigError("controller", f"{name}.period", period,
                          f"a whole multiple of the simulator tick {dt:g} s (e.g. {max(k, 1) * dt:g} s)")
    return k


def simulate(plant, controller: Controller, reference, *, duration: float | None = None,
             options: SimOptions | None = None, progress: Callable[[float], None] | None = None,
             config: dict | None = None) -> SimResult:
    """Run ``controller`` on ``plant`` along ``reference`` (a :class:`~adrcarm.traj.JointReference`).

    The reference's sample step must equal the tick; past its end the last sample is held. The
    plant starts at rest at ``reference.q[0]``. ``progress(fraction)`` is called now and then.
    Returns a :class:`SimResult`; ``config`` is stored in it alongside the plant's own.
    """
    opt = options or SimOptions()
    dt = opt.dt
    n = plant.n
    if reference.n != n:
        raise ConfigError("reference", "q", reference.q.shape, f"(N, {n}) for this {n}-joint plant")
    if len(reference) > 1 and abs(reference.dt - dt) > 1e-12:
        raise ConfigError("reference", "dt", reference.dt, f"the simulator tick {dt:g} s")
    T = duration if duration is not None else float(reference.t[-1])
    N = int(round(T / dt)) + 1
    if opt.record_every < 1:
        raise ConfigError("simulator", "record_every", opt.record_every, "a whole number >= 1")

    tasks = controller.tasks()
    schedule = [(ticks_per_period(tk.period, dt, tk.name), tk.update) for tk in tasks]

    plant.reset(reference.q[0])
    controller.reset(_peek(plant))

    rec = opt.record_every
    n_rec = (N - 1) // rec + 1
    probes = controller.probes()
    store = {name: np.empty((n_rec, n)) for name in PLANT_SIGNALS}
    store.update({f"ctrl.{k}": np.empty((n_rec, np.size(v))) for k, v in probes.items()})
    probe_store = [(k, store[f"ctrl.{k}"]) for k in probes]
    s_q, s_qd, s_qm, s_qdm, s_y, s_icmd, s_i, s_tl = (store[k] for k in PLANT_SIGNALS)

    N_ref = len(reference)
    speed_limit = np.ascontiguousarray(opt.max_speed_factor * np.asarray(getattr(plant.robot, "qd_max", np.full(n, 10.0)), dtype=float))
    t_wall = _time.perf_counter()
    every = max(1, N // 100)
    r = 0
    for k in range(N):
        t = k * dt
        y = plant.measure()                                   # 1 sample
        for m, update in schedule:                            # 2 update
            if k % m == 0:
                update(k, t, y)
        i_cmd = np.array(controller.command, dtype=float)     # 3 hold
        if k % rec == 0:                                      # record the state at t_k
            s_q[r] = plant.q
            s_qd[r] = plant.qd
            s_qm[r] = plant.theta
            s_qdm[r] = plant.thetad
            s_y[r] = y
            s_icmd[r] = i_cmd
            s_i[r] = plant.i
            s_tl[r] = plant.tau_load
            probes = controller.probes()  # asked every time: a controller may rebind its arrays
            for name, dst in probe_store:
                dst[r] = probes[name]
            r += 1
        if k == N - 1:
            break
        plant.step(i_cmd, t, dt)                              # 4 integrate
        _check(plant, reference, min(k + 1, N_ref - 1), (k + 1) * dt, speed_limit, opt, i_cmd)
        if progress is not None and k % every == 0:
            progress(k / N)
    if progress is not None:
        progress(1.0)
    wall = _time.perf_counter() - t_wall
    # what follows from the recorded ticks alone is filled in after the loop
    ticks = np.arange(r) * rec
    s_qm[:r] *= plant.eta                                     # motor side: eta theta
    s_qdm[:r] *= plant.eta
    kr = np.minimum(ticks, N_ref - 1)
    store = {"q_ref": reference.q[kr], "qd_ref": reference.qd[kr], **store}
    cfg = {"simulator": {"dt": dt, "duration": T, "record_every": rec,
                         "tasks": [{"name": tk.name, "period": tk.period} for tk in tasks]},
           "plant": plant.resolved_config(),
           "robot": {"name": getattr(plant.robot, "name", "?"), "source": str(getattr(plant.robot, "source", "")),
                     "eta": np.asarray(plant.eta).tolist()}}
    if config:
        cfg.update(config)
    return SimResult(time=ticks * dt, signals={k: v[:r] for k, v in store.items()}, config=cfg,
                     meta={"wall_time_s": wall, "ticks": N, "real_time_factor": T / wall if wall > 0 else None})


def _peek(plant) -> np.ndarray:
    """The encoder value at reset without advancing the delay line (for controller.reset)."""
    y = plant.eta * plant.theta
    if plant.config.sensors.quantize:
        y = np.round(y / plant.encoder_resolution) * plant.encoder_resolution
    return y


def _check(plant, reference, kr, t, speed_limit, opt, i_cmd) -> None:
    q, qd = plant.q, plant.qd
    status, j = state_status(q, qd, plant.theta, reference.q[kr], speed_limit, opt.max_position_error)
    if status == OK:
        return
    if status == NONFINITE:
        cause = "non-finite current command" if not np.isfinite(i_cmd[j]) else "non-finite state"
        raise SimulationDiverged(j, t, f"{cause} (q = {q[j]}, qd = {qd[j]}, i_cmd = {i_cmd[j]})")
    if status == TOO_FAST:
        raise SimulationDiverged(j, t, f"joint speed {qd[j]:.3g} rad/s exceeds {speed_limit[j]:.3g} rad/s "
                                       f"({opt.max_speed_factor:g}x its limit): the loop is unstable; "
                                       f"check the gains and periods")
    err = abs(q[j] - reference.q[kr][j])
    raise SimulationDiverged(j, t, f"tracking error {err:.3g} rad exceeds {opt.max_position_error} rad: "
                                   f"the loop has lost the reference")
