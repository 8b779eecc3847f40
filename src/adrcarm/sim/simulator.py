"""Multi-rate sampled-data simulation: an integer-tick scheduler around the continuous plant.

The order of a tick is a contract (docs/architecture.md, tested in tests/sim):

1. **sample** -- the encoder reads the plant at ``t_k`` (noise, quantisation, delay);
2. **update** -- each task with ``k % ticks_per_period == 0`` runs, in the controller's list order,
   all with the same sample;
3. **hold** -- the controller's current command is read once and held (zero-order hold);
4. **integrate** -- the plant advances to ``t_{k+1}`` with the command held;
5. **record** -- the sample, the command and the state at ``t_k`` are stored; a non-finite or
   runaway state stops the run with :class:`~adrcarm.errors.SimulationDiverged`.

Two engines run this contract. ``engine="compiled"`` (the default) runs all ticks in one numba
loop (:mod:`adrcarm.sim.engine`); ``engine="python"`` is the readable reference below
(:func:`_python_loop`), which calls the same compiled plant kernels and controller tasks from
Python once per tick, and the path for a controller written in Python (a ``Controller`` without
``compiled()``; the default engine then runs it too). Both see the same noise, drawn before the
run from the plant's seeded generator, and record what the plant (``plant.SIGNALS``) and the
controller (``probes()``) declare.

The plant protocol (docs/plant.md): ``plant.reset(q0)`` fills ``plant.state``; ``plant.model`` is
frozen; ``plant.kernels`` (default: the kernels registered for the class of ``plant.model``) has ``measure, peek, step,
record, check``; ``plant.draw_noise(N)``, ``plant.load_table(times)``, ``plant.SIGNALS``,
``plant.resolved_config()``, ``plant.n``, and optionally ``plant.speed_limit`` (joint speed limits
[rad/s]; without it no speed check, the other checks stay), ``plant.describe()`` (the arm's name,
file and gear ratios for the result's config) and ``plant.robot`` (for a ``diagnose`` callable
the caller passes, e.g. :func:`adrcarm.analysis.diagnosis.diagnose`).
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass
from typing import Callable

import numba
import numpy as np
from numba import typed

from ..errors import ConfigError, SimulationDiverged
from ..tick import TICK
from ..traj.trajectory import check_duration
from . import engine as _engine
from ._check import LOST, NONFINITE, OK, TOO_FAST
from .controller import Controller
from .result import SimResult

ENGINES = ("compiled", "python")

try:
    from numba._dispatcher import compute_fingerprint as _fingerprint
except ImportError:  # another numba: numba.typeof (slower) in batch_key
    _fingerprint = None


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

    dt: float = TICK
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


def plant_kernels(plant):
    """The plant's compiled kernels: ``plant.kernels``, else those registered for the class of
    ``plant.model`` (:func:`adrcarm.sim.engine.register_kernels`; the package's plant registers
    :mod:`adrcarm.plant.kernels`)."""
    k = getattr(plant, "kernels", None)
    if k is None:
        k = _engine.registered_kernels(getattr(plant, "model", None))
    if k is None:
        raise ConfigError("plant", "kernels", type(plant).__name__,
                          "compiled kernels: a plant.kernels attribute, or kernels registered for "
                          "its model's class (adrcarm.sim.engine.register_kernels)")
    return k


class _Run:
    """Everything one run needs, prepared in Python before the loop (shared by both engines)."""

    def __init__(self, plant, controller, reference, duration, options, diagnose=None):
        opt = options or SimOptions()
        self.diagnose = diagnose
        self.opt = opt
        dt = self.dt = opt.dt
        n = self.n = plant.n
        if reference.n != n:
            raise ConfigError("reference", "q", reference.q.shape, f"(N, {n}) for this {n}-joint plant")
        if len(reference) > 1 and abs(reference.dt - dt) > 1e-12:
            raise ConfigError("reference", "dt", reference.dt, f"the simulator tick {dt:g} s")
        if opt.record_every < 1 or int(opt.record_every) != opt.record_every:
            raise ConfigError("simulator", "record_every", opt.record_every, "a whole number >= 1")
        if duration is not None and not (np.isfinite(duration) and duration >= 0):
            raise ConfigError("simulator", "duration", duration, "a time >= 0 s")
        self.T = duration if duration is not None else float(reference.t[-1])
        check_duration(self.T, dt)                       # before anything is allocated per tick
        N = self.N = int(round(self.T / dt)) + 1
        self.plant, self.controller, self.reference = plant, controller, reference
        self.task_list = controller.tasks()
        self.periods = [ticks_per_period(tk.period, dt, tk.name) for tk in self.task_list]
        self.rec = int(opt.record_every)
        self.n_rec = (N - 1) // self.rec + 1
        self.K = plant_kernels(plant)
        self.signals = tuple(plant.SIGNALS)
        self.q_ref = np.ascontiguousarray(reference.q, dtype=float)
        qd_max = getattr(plant, "speed_limit", None)
        qd_max = np.full(n, np.inf) if qd_max is None else np.broadcast_to(np.asarray(qd_max, dtype=float), (n,))
        self.speed_limit = np.ascontiguousarray(opt.max_speed_factor * qd_max)
        # before the run: the plant at rest at the first reference sample, the noise of every
        # tick from the run's seeded generator, the load of every tick
        plant.reset(reference.q[0])
        self.model, self.state = plant.model, plant.state
        ny, ni = plant.draw_noise(N)
        self.noise_y = np.ascontiguousarray(ny, dtype=float).reshape(N, n)
        self.noise_i = np.ascontiguousarray(ni, dtype=float).reshape(N, n)
        self.load = np.ascontiguousarray(plant.load_table(np.arange(N) * dt), dtype=float).reshape(N, n)
        self.y = np.zeros(n)
        self.i_cmd = np.zeros(n)
        self.K.peek(self.model, self.state, self.y)      # the encoder at reset, delay line untouched
        controller.reset(self.y.copy())
        self.out_sig = np.zeros((self.n_rec, len(self.signals), n))

    def diverged(self, status, joint, tick, r=0, probes=None, engine="compiled", config=None):
        """The :class:`SimulationDiverged` of a check's status, with the state that caused it and,
        given a ``diagnose`` callable, the likely cause it names from the ``r`` ticks recorded;
        its ``series`` is the :class:`SimResult` of those ticks (what led up to it)."""
        exc = self._diverged(status, joint, tick)
        series = self.result(self.out_sig, probes or {}, r, 0.0, engine, config)
        cause = None
        if self.diagnose is not None:
            try:
                cause = self.diagnose(self.plant, self.controller, joint, series.signals,
                                      self.dt * self.rec)
            except Exception as err:  # the diagnosis must never hide the divergence itself
                cause = f"(no diagnosis: {type(err).__name__}: {err})"
        if cause:
            exc = SimulationDiverged(exc.joint, exc.time, f"{exc.reason}; {cause}")
        exc.series = series
        return exc

    def _diverged(self, status, joint, tick):
        t = tick * self.dt
        sig = np.zeros((len(self.signals), self.n))
        kl = min(tick, self.N - 1)
        self.K.record(self.model, self.state, self.y, self.i_cmd, self.load[kl], sig)
        val = {name: sig[a, joint] for a, name in enumerate(self.signals)}
        q, qd, i_cmd = val.get("q", np.nan), val.get("qd", np.nan), self.i_cmd[joint]
        opt = self.opt
        if status == NONFINITE:
            cause = "non-finite current command" if not np.isfinite(i_cmd) else "non-finite state"
            return SimulationDiverged(joint, t, f"{cause} (q = {q}, qd = {qd}, i_cmd = {i_cmd})")
        if status == TOO_FAST:
            lim = self.speed_limit[joint]
            return SimulationDiverged(joint, t, f"joint speed {qd:.3g} rad/s exceeds {lim:.3g} rad/s "
                                                f"({opt.max_speed_factor:g}x its limit): the loop is "
                                                f"unstable; check the gains and periods")
        if status == LOST:
            kr = min(tick, len(self.q_ref) - 1)
            err = abs(q - self.q_ref[kr, joint])
            return SimulationDiverged(joint, t, f"tracking error {err:.3g} rad exceeds "
                                                f"{opt.max_position_error} rad: the loop has lost "
                                                f"the reference")
        return SimulationDiverged(joint, t, f"divergence check status {status}")

    def result(self, store_sig, probes, r, wall, engine, config):
        rec, dt = self.rec, self.dt
        ticks = np.arange(r) * rec
        kr = np.minimum(ticks, len(self.reference) - 1)
        store = {"q_ref": self.reference.q[kr], "qd_ref": self.reference.qd[kr]}
        for a, name in enumerate(self.signals):
            store[name] = np.ascontiguousarray(store_sig[:r, a, :])
        for name, arr in probes.items():
            store[f"ctrl.{name}"] = arr[:r]
        plant = self.plant
        arm = plant.describe() if hasattr(plant, "describe") else {}
        cfg = {"simulator": {"dt": dt, "duration": self.T, "record_every": rec, "engine": engine,
                             "tasks": [{"name": tk.name, "period": tk.period} for tk in self.task_list]},
               "plant": plant.resolved_config(),
               "robot": {"name": arm.get("name", "?"), "source": arm.get("source", ""), "eta": arm.get("eta")}}
        if config:
            cfg.update(config)
        return SimResult(time=ticks * dt, signals=store, config=cfg,
                         meta={"wall_time_s": wall, "ticks": self.N, "engine": engine,
                               "real_time_factor": self.T / wall if wall > 0 else None})


def simulate(plant, controller: Controller, reference, *, duration: float | None = None,
             options: SimOptions | None = None, progress: Callable[[float], None] | None = None,
             config: dict | None = None, engine: str = "compiled",
             diagnose: Callable | None = None) -> SimResult:
    """Run ``controller`` on ``plant`` along ``reference`` (a :class:`~adrcarm.traj.JointReference`).

    The reference's sample step must equal the tick; past its end the last sample is held. The
    plant starts at rest at ``reference.q[0]``. ``engine``: ``"compiled"`` (one numba loop; a
    controller without ``compiled()`` runs on the Python engine) or ``"python"`` (the reference
    loop; ``progress(fraction)`` is called now and then there, and at the end with both).
    Returns a :class:`SimResult`; ``config`` is stored in it alongside the plant's own.
    ``diagnose(plant, controller, joint, signals, dt)``, if given, names the likely cause of a
    divergence from the signals recorded up to it (every ``dt`` s): a sentence appended to the
    :class:`SimulationDiverged`'s reason, or None (``adrcarm.analysis.diagnosis.diagnose``).
    """
    if engine not in ENGINES:
        raise ConfigError("simulator", "engine", engine, f"one of {', '.join(ENGINES)}")
    if engine == "compiled" and not hasattr(controller, "compiled"):
        engine = "python"
    run = _Run(plant, controller, reference, duration, options, diagnose)
    if engine == "python":
        return _python_loop(run, progress, config)
    return _compiled_loop(run, progress, config)


def _python_loop(run: _Run, progress, config) -> SimResult:
    """The tick contract, one Python iteration per tick (the readable reference)."""
    K, model, state = run.K, run.model, run.state
    ctrl = run.controller
    schedule = [(m, tk.update) for m, tk in zip(run.periods, run.task_list)]
    probes = ctrl.probes()
    probe_store = {name: np.zeros((run.n_rec, np.size(v))) for name, v in probes.items()}
    N, rec, dt, y, i_cmd = run.N, run.rec, run.dt, run.y, run.i_cmd
    n_ref = len(run.q_ref)
    every = max(1, N // 100)
    r = 0
    t_wall = _time.perf_counter()
    for k in range(N):
        t = k * dt
        K.measure(model, state, run.noise_y[k], y)            # 1 sample
        y_k = y.copy()        # the tasks' own array: a controller may keep it (a previous sample)
        for m, update in schedule:                            # 2 update, in list order
            if k % m == 0:
                update(k, t, y_k)
        i_cmd[:] = ctrl.command                               # 3 hold
        if k % rec == 0:                                      # record the state at t_k
            K.record(model, state, y, i_cmd, run.load[k], run.out_sig[r])
            probes = ctrl.probes()  # asked every time: a controller may rebind its arrays
            for name, dst in probe_store.items():
                dst[r] = probes[name]
            r += 1
        if k == N - 1:
            break
        K.step(model, state, i_cmd, run.load[k], run.noise_i[k], dt)   # 4 integrate
        kr = k + 1 if k + 1 < n_ref else n_ref - 1                     # 5 check t_{k+1}
        status, joint = K.check(model, state, run.q_ref[kr], run.speed_limit,
                                run.opt.max_position_error)
        if status != OK:
            raise run.diverged(status, joint, k + 1, r, probe_store, "python", config)
        if progress is not None and k % every == 0:
            progress(k / N)
    if progress is not None:
        progress(1.0)
    wall = _time.perf_counter() - t_wall
    return run.result(run.out_sig, probe_store, r, wall, "python", config)


def _task_slots(run: _Run, cc):
    """``(m0, f0, m1, f1, m2, f2)`` of a compiled controller (``m = 0``: empty slot)."""
    if len(cc.tasks) > 3:
        raise ConfigError("controller", "tasks", len(cc.tasks), "at most 3 tasks for the compiled "
                                                               "engine (use engine='python')")
    slots = []
    for m, (_, _, fn) in zip(run.periods, cc.tasks):
        slots += [m, fn]
    while len(slots) < 6:
        slots += [0, _engine.no_task]
    return slots


def _compiled_loop(run: _Run, progress, config) -> SimResult:
    cc = run.controller.compiled()
    slots = _task_slots(run, cc)
    P = cc.state.probes.shape[0]
    out_probe = np.zeros((run.n_rec, P, run.n))
    K = run.K
    t_wall = _time.perf_counter()
    tail = (cc.params, cc.state, run.q_ref, run.speed_limit, float(run.opt.max_position_error),
            float(run.dt), run.N, run.rec, run.out_sig, out_probe, run.y, run.i_cmd)
    if _engine.serves(K, run.model, cc.params, [t[2] for t in cc.tasks]):
        # registered kernels and tasks: the disk-cached loop
        status, joint, tick, r = _engine.registered_loop(
            run.model, run.state, run.noise_y, run.noise_i, run.load, slots[0], slots[2], slots[4],
            *tail)
    else:
        status, joint, tick, r = _engine.run_loop(
            K.measure, K.step, K.record, K.check, run.model, run.state, run.noise_y, run.noise_i,
            run.load, *slots, *tail)
    wall = _time.perf_counter() - t_wall
    probes = {name: out_probe[:, a, :] for a, name in enumerate(cc.probe_names)}
    if status != OK:
        raise run.diverged(status, joint, tick, r, probes, "compiled", config)
    if progress is not None:
        progress(1.0)
    return run.result(run.out_sig, probes, r, wall, "compiled", config)


def batch_key(plant, controller, options: SimOptions | None = None):
    """What the runs of one :func:`simulate_batch` call must share, as a hashable value: runs with
    equal keys (and the same ``options``) can go into one compiled call. The plant kernels, the
    controller's compiled tasks and their periods in ticks, ``record_every``, and the numba types
    of the plant's and the controller's records. None for a controller without ``compiled()``
    (it runs on the Python engine, one run at a time)."""
    if not hasattr(controller, "compiled"):
        return None
    opt = options or SimOptions()
    cc = controller.compiled()
    periods = tuple(ticks_per_period(period, opt.dt, name) for name, period, _ in cc.tasks)
    records = (cc.params, cc.state, getattr(plant, "model", None), getattr(plant, "state", None))
    return (plant_kernels(plant), tuple(fn for _, _, fn in cc.tasks), periods, opt,
            tuple(_numba_type(x) for x in records))


def _numba_type(x):
    """A value that is equal for two values of one numba type: the class and numba's own
    fingerprint of the value's type (what a dispatcher looks its types up by; a few us, where
    ``numba.typeof`` of a record takes 0.2 ms), or ``numba.typeof`` for what has none."""
    if _fingerprint is not None:
        try:
            return type(x), _fingerprint(x)
        except Exception:  # noqa: BLE001 -- a value numba does not fingerprint
            pass
    return numba.typeof(x)


def simulate_batch(plants, controllers, references, *, duration=None,
                   options: SimOptions | None = None, configs=None, diagnose=None) -> list:
    """Run a batch of runs in ONE compiled call; returns a list with a :class:`SimResult` per run,
    or the :class:`SimulationDiverged` of a run that diverged (the others still complete).

    The runs must share what :func:`batch_key` names (plant kernels, the controller's compiled
    tasks and periods, the types of their records: same robot structure and controller class);
    they may differ in every parameter, seed, reference and duration (``duration``: one for
    every run, a sequence with one per run, or None: each reference's end). Registered kernels
    and tasks (the package's plant and controller kinds) run in the disk-cached batch (a new
    process compiles nothing); other compiled tasks in one compiled once per process and
    structure. Each result's ``wall_time_s`` is its share of the call, in proportion to the
    ticks it ran; ``diagnose`` as in :func:`simulate`.
    """
    if not (len(plants) == len(controllers) == len(references)) or not plants:
        raise ConfigError("simulator", "batch", (len(plants), len(controllers), len(references)),
                          "as many plants as controllers and references (at least one run)")
    durations = list(duration) if np.iterable(duration) else [duration] * len(plants)
    if len(durations) != len(plants):
        raise ConfigError("simulator", "duration", len(durations), f"one duration per run ({len(plants)})")
    keys = [batch_key(p, c, options) for p, c in zip(plants, controllers)]
    for c, k in zip(controllers, keys):
        if k is None or k != keys[0]:
            raise ConfigError("simulator", "batch", type(c).__name__,
                              "runs of compiled controllers that share plant kernels, controller "
                              "tasks, periods, record_every and record types (split the batch)")
    runs = [_Run(p, c, r, d, options, diagnose)
            for p, c, r, d in zip(plants, controllers, references, durations)]
    ccs = [run.controller.compiled() for run in runs]
    first = runs[0]
    slots = _task_slots(first, ccs[0])
    K = first.K
    cached = _engine.serves(K, first.model, ccs[0].params, [t[2] for t in ccs[0].tasks])
    L = _engine.typed_list if cached else typed.List
    out_probes = [np.zeros((run.n_rec, cc.state.probes.shape[0], run.n)) for run, cc in zip(runs, ccs)]
    result = np.zeros((len(runs), 4), dtype=np.int64)
    t_wall = _time.perf_counter()
    args = (L([r.model for r in runs]), L([r.state for r in runs]),
            L([r.noise_y for r in runs]), L([r.noise_i for r in runs]), L([r.load for r in runs]))
    tail = (L([cc.params for cc in ccs]), L([cc.state for cc in ccs]),
            L([r.q_ref for r in runs]), L([r.speed_limit for r in runs]),
            float(first.opt.max_position_error), float(first.dt), np.array([r.N for r in runs], np.int64),
            first.rec, L([r.out_sig for r in runs]), L(out_probes), L([r.y for r in runs]),
            L([r.i_cmd for r in runs]), result)
    if cached:      # registered kernels and tasks: the disk-cached batch
        _engine.registered_batch(*args, slots[0], slots[2], slots[4], *tail)
    else:
        _engine.batch_loop(K.measure, K.step, K.record, K.check, *args, *slots, *tail)
    wall = _time.perf_counter() - t_wall
    ticks = result[:, 2].astype(float)
    share = ticks / ticks.sum() if ticks.sum() > 0 else np.full(len(runs), 1.0 / len(runs))
    out = []
    configs = configs or [None] * len(runs)
    for b, (run, cc) in enumerate(zip(runs, ccs)):
        status, joint, tick, r = (int(v) for v in result[b])
        probes = {name: out_probes[b][:, a, :] for a, name in enumerate(cc.probe_names)}
        if status != OK:
            out.append(run.diverged(status, joint, tick, r, probes, "compiled-batch", configs[b]))
            continue
        res = run.result(run.out_sig, probes, r, wall * share[b], "compiled-batch", configs[b])
        out.append(res)
    return out
