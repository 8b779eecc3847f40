"""Running a study: batches of runs on a Dask cluster (or in this process), rows into the store.

The work goes out as small picklable :class:`~adrcarm.scenario.RunSpec` lists; a worker rebuilds
robots, references, nominal models and feedforward tables from them (cached per worker process,
so each is built -- and each compiled kernel compiled -- once per worker) and sends back one plain
row per run. Only this process writes the store, a part at a time, so a row exists once per run
key: a batch lost with a killed worker is run again by Dask on another worker and arrives once;
an interrupted study keeps every part already written and the next one skips those runs.

``workers=0`` runs the same batches in this process (debugging, benchmarks); ``scheduler`` sends
them to an existing cluster (``tcp://host:8786``: dask-jobqueue, Kubernetes, ``dask scheduler``),
whose workers must have adrcarm installed; otherwise a ``LocalCluster`` of one single-threaded
process per core is started and closed at the end.

Ctrl-C reaches the whole process group of a terminal. The study process alone answers it, also
while its LocalCluster starts (:func:`_start_local_cluster`: the start runs in a thread of its
own, so this one stays interruptible, and is stopped at once); the worker processes start with
SIGINT blocked and then ignore it (:class:`~adrcarm.study._dask_worker.StudyWorker`).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import signal
import socket
import threading
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa

from ..errors import ConfigError
from .spec import PlannedRun, Study
from .store import RunStore

#: columns of every row besides the factors and the metrics
BASE_COLUMNS = [("key", pa.string()), ("sample", pa.int64()), ("grid", pa.int64()),
                ("controller", pa.string()), ("seed", pa.int64())]
TAIL_COLUMNS = [("status", pa.string()), ("diagnosis", pa.string()), ("wall_time_s", pa.float64()),
                ("worker", pa.string())]
#: Metrics.to_row() columns that time the run rather than measure it (they differ between two
#: identical runs); kept out of the metric columns
TIMING = ("real_time_factor",)


def metric_columns(spec) -> list[str]:
    """The metric columns of a run of ``spec`` (Metrics.to_row() names, timing left out)."""
    from ..scenario import Metrics

    n = spec.load_robot().n
    cols = [c for c in Metrics.failed(n).to_row() if c not in TIMING]
    if spec.path_dict().get("cycles", 1) > 1:
        cols += ["rep_t_mean_mm", "rep_delta_eq40_mm", "rep_rp_iso9283_mm"]
    return cols


def _factor_type(f) -> pa.DataType:
    if f.kind in ("choice", "grid"):
        v = f.params[0]
        if isinstance(v, bool):
            return pa.bool_()
        if isinstance(v, str):
            return pa.string()
        if all(isinstance(x, int) for x in f.params):
            return pa.int64()
    return pa.float64()


def row_schema(study: Study) -> pa.Schema:
    """The Parquet schema of a study's rows: run identity, factors, metrics, outcome."""
    metrics = list(study.metrics) if study.metrics else metric_columns(study.runs[0].spec)
    fields = list(BASE_COLUMNS) + [(f.key, _factor_type(f)) for f in study.factors]
    fields += [(m, pa.float64()) for m in metrics] + list(TAIL_COLUMNS)
    return pa.schema(fields)


# ---------------------------------------------------------------------- on the worker
#: simulated ticks (summed over its runs) at which a worker makes a compiled call. A call holds
#: every run's recorded signals, probes, noise, load and reference tables at once (about 1 kB a
#: tick for a 6-joint arm), so a call is kept to a few runs' worth: two runs of the 3.9 s circle
#: of robustness-mc, every run of a kind for short runs (docs/studies.md gives the measurement).
CALL_TICKS = 32_768


def run_batch(specs: list, keys: list[str], keep_series: bool = False) -> list[dict]:
    """Run ``specs`` in this process; one row (dict) per run, in their order.

    Each run is built on its own (:func:`~adrcarm.scenario.run.build_run`); the runs that can
    share one compiled call (equal :func:`~adrcarm.sim.batch_key`: the same plant kernels,
    controller kind, task periods, tick and ``record_every``) are simulated together by
    :func:`~adrcarm.sim.simulate_batch`, a call as soon as the runs waiting for it reach
    :data:`CALL_TICKS` ticks and one for the rest at the end, and each result is measured as
    :func:`~adrcarm.scenario.execute_run` measures it (:func:`~adrcarm.scenario.run.run_outcome`),
    so the rows are those of the runs one by one. Runs on the Python engine (``engine =
    "python"``) run one by one. A run's ``wall_time_s`` is its own build and measuring plus its
    share of its call, in proportion to the ticks it simulated.

    A diverged run is a row with status ``diverged`` and the simulator's diagnosis. Any other
    error of one run becomes status ``failed`` with the error as diagnosis (not stored: the next
    study retries it), so one bad run never loses the batch (a call that raises is run again one
    by one, so the error lands on its own run). With ``keep_series`` the row also carries the
    :class:`~adrcarm.sim.SimResult` under ``"result"``.
    """
    from ..scenario.run import build_run, sim_options
    from ..sim import batch_key

    worker = f"{socket.gethostname()}:{os.getpid()}"
    rows: list = [None] * len(specs)
    pending = defaultdict(list)      # batch key -> [(index, build_run's tuple, build seconds, ticks)]
    for i, (spec, key) in enumerate(zip(specs, keys)):
        if spec.engine == "python":
            rows[i] = _run_one(spec, key, keep_series)
            continue
        t0 = time.perf_counter()
        try:
            built = build_run(spec)
            group = batch_key(built[0], built[1], sim_options(spec))
        except Exception as exc:  # noqa: BLE001 -- reported per run, the study goes on
            rows[i] = _failed_row(exc, time.perf_counter() - t0)
            continue
        if group is None:
            rows[i] = _run_one(spec, key, keep_series)
            continue
        pending[group].append((i, built, time.perf_counter() - t0, _ticks(spec, built[2])))
        if sum(m[3] for m in pending[group]) >= CALL_TICKS:
            _simulate_together(pending.pop(group), specs, keys, keep_series, rows)
    for members in pending.values():
        _simulate_together(members, specs, keys, keep_series, rows)
    for row, key in zip(rows, keys):
        row.update(key=key, worker=worker)
    return rows


def _ticks(spec, reference) -> int:
    """About how many ticks the run simulates (for :data:`CALL_TICKS`; the simulator checks the
    duration)."""
    d = spec.duration
    if d is None or not math.isfinite(d):
        return len(reference)
    return max(1, int(d / spec.tick) + 1)


def _simulate_together(members, specs, keys, keep_series: bool, rows: list) -> None:
    """One :func:`~adrcarm.sim.simulate_batch` call over built runs of one batch key; their rows
    into ``rows``."""
    from ..errors import SimulationDiverged
    from ..scenario.run import run_outcome, sim_config, sim_options
    from ..sim import simulate_batch

    idx = [m[0] for m in members]
    built = [m[1] for m in members]
    t0 = time.perf_counter()
    try:
        sims = simulate_batch([b[0] for b in built], [b[1] for b in built], [b[2] for b in built],
                              duration=[specs[i].duration for i in idx], options=sim_options(specs[idx[0]]),
                              configs=[sim_config(specs[i], keys[i], b[1]) for i, b in zip(idx, built)])
    except Exception:  # noqa: BLE001 -- one run's error: each run on its own finds it
        for i in idx:
            rows[i] = _run_one(specs[i], keys[i], keep_series)
        return
    call = time.perf_counter() - t0
    ticks = [round(r.time / specs[i].tick) if isinstance(r, SimulationDiverged) else r.meta["ticks"]
             for i, r in zip(idx, sims)]
    for (i, b, t_build, _), res, n_ticks in zip(members, sims, ticks):
        elapsed = t_build + call * n_ticks / sum(ticks)
        t1 = time.perf_counter()
        try:
            rows[i] = _row(run_outcome(specs[i], keys[i], b, res, elapsed=elapsed, keep_series=keep_series),
                           keep_series)
        except Exception as exc:  # noqa: BLE001
            rows[i] = _failed_row(exc, elapsed + time.perf_counter() - t1)
    members.clear()         # the runs' arrays go as soon as their rows are made


def _run_one(spec, key: str, keep_series: bool) -> dict:
    """The row of one run simulated on its own (:func:`~adrcarm.scenario.execute_run`)."""
    from ..scenario import execute_run

    t0 = time.perf_counter()
    try:
        return _row(execute_run(spec, keep_series=keep_series, key=key), keep_series)
    except Exception as exc:  # noqa: BLE001 -- reported per run, the study goes on
        return _failed_row(exc, time.perf_counter() - t0)


def _row(out, keep_series: bool) -> dict:
    row = {k: v for k, v in out.metrics.to_row().items() if k not in TIMING}
    row.update(status=out.status, diagnosis=out.diagnosis, wall_time_s=out.wall_time_s)
    if keep_series:
        row["result"] = out.result
    return row


def _failed_row(exc: Exception, wall: float) -> dict:
    return {"status": "failed", "diagnosis": f"{type(exc).__name__}: {exc}", "wall_time_s": wall}


# ---------------------------------------------------------------------- executors
class SerialExecutor:
    """Batches one after the other in this process."""

    workers = 0
    description = "in this process"

    def map_unordered(self, batches):
        for b in batches:
            yield b, run_batch(*b), None

    def close(self):
        pass


class DaskExecutor:
    """Batches as futures on a Dask cluster: a new LocalCluster, or an existing one by address."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None):
        from dask.distributed import Client, LocalCluster

        self.cluster = None
        if scheduler:
            try:
                self.client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise ConfigError(None, "--scheduler", scheduler, f"the address of a running Dask scheduler "
                                  f"(e.g. tcp://host:8786); connecting failed: {exc}") from None
            self.description = f"the Dask cluster at {scheduler}"
        else:
            n = workers or os.cpu_count() or 1
            # one single-threaded process per core; numba and BLAS stay on that thread; the
            # scheduler's HTTP server on any free port (another cluster may hold 8787)
            env = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                   "MKL_NUM_THREADS": "1"}
            self.cluster = _start_local_cluster(n_workers=n, threads_per_worker=1, processes=True,
                                                dashboard_address=":0", env=env, silence_logs=logging.ERROR)
            try:
                self.client = Client(self.cluster)
                from ._dask_worker import StudyWorker

                self.client.register_plugin(StudyWorker())
            except BaseException:
                self.close()
                raise
            self.description = f"a LocalCluster of {n} worker process{'es' if n > 1 else ''}"
        self.workers = len(self.client.nthreads()) if not self.cluster else n

    def map_unordered(self, batches):
        from dask.distributed import as_completed

        futs = {}
        for i, b in enumerate(batches):
            f = self.client.submit(run_batch, *b, pure=False, key=f"adrcarm-batch-{i}-{os.urandom(4).hex()}")
            futs[f] = b
        try:
            for fut in as_completed(list(futs)):
                b = futs.pop(fut)
                try:
                    yield b, fut.result(), None
                except Exception as exc:  # noqa: BLE001 -- e.g. KilledWorker after Dask's retries
                    yield b, None, f"{type(exc).__name__}: {exc}"
                fut.release()
        finally:
            for f in futs:
                f.cancel()

    def close(self):
        try:
            if getattr(self, "client", None) is not None:
                self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()


#: how long an interrupted cluster start may take to stop before this process goes on without it [s]
_ABANDON_WAIT_S = 10.0


def _start_local_cluster(**kwargs):
    """``LocalCluster(**kwargs)``, started so that Ctrl-C and SIGTERM stop the start itself.

    The cluster starts in a thread of its own whose SIGINT is blocked: its event loop thread, and
    through it every worker process its nannies spawn (also one restarted later), inherit the
    blocked SIGINT, so a terminal's Ctrl-C never reaches a worker, not even in the second it
    imports. This thread keeps its handler and waits interruptibly (not ``Thread.join``, which an
    interrupt leaves believing the thread has ended). On an interrupt the start is abandoned: the
    worker processes it started are killed, so it fails at once (Dask's logging is silenced
    meanwhile: the failure is ours), or a cluster that came up in that instant is closed; then
    the interrupt goes on up, within a fraction of a second.

    multiprocessing starts its resource tracker with SIGINT blocked and *unblocks* it afterwards in
    the thread that started it; it is started here, before the mask, so that does not happen in
    the start thread (and the tracker's own start-up cannot be interrupted either).
    """
    import multiprocessing as mp
    from multiprocessing import resource_tracker

    from dask.distributed import LocalCluster

    state = {"cluster": None, "error": None, "abandoned": False}
    done, lock = threading.Event(), threading.Lock()
    ours_before = set(mp.active_children())

    def start():
        try:
            cluster = LocalCluster(**kwargs)
        except BaseException as exc:  # noqa: BLE001 -- handed to the waiting thread
            state["error"] = exc
        else:
            with lock:
                keep = not state["abandoned"]
                if keep:
                    state["cluster"] = cluster
            if not keep:
                with contextlib.suppress(Exception):
                    cluster.close()
        finally:
            done.set()

    resource_tracker.ensure_running()
    mask = hasattr(signal, "pthread_sigmask")
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if mask else None
    try:
        threading.Thread(target=start, name="adrcarm LocalCluster start", daemon=True).start()
    finally:
        if mask:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
    try:
        while not done.wait(0.1):
            pass
    except BaseException:
        _abandon_start(state, lock, done, ours_before)
        raise
    if state["error"] is not None:
        raise state["error"]
    return state["cluster"]


def _abandon_start(state, lock, done, ours_before) -> None:
    """Stop a cluster start nobody waits for any more (see :func:`_start_local_cluster`)."""
    import multiprocessing as mp

    log = logging.getLogger("distributed")
    level = log.level
    log.setLevel(logging.CRITICAL + 1)
    try:
        with lock:
            state["abandoned"] = True
            cluster, state["cluster"] = state["cluster"], None
        if cluster is not None:          # it came up just now
            with contextlib.suppress(Exception):
                cluster.close()
            return
        deadline = time.monotonic() + _ABANDON_WAIT_S
        while not done.is_set() and time.monotonic() < deadline:
            for p in set(mp.active_children()) - ours_before:
                with contextlib.suppress(Exception):
                    p.kill()
            done.wait(0.05)
    finally:
        log.setLevel(level)


def make_executor(workers: int | None, scheduler: str | None):
    if scheduler:
        return DaskExecutor(scheduler=scheduler)
    if workers == 0:
        return SerialExecutor()
    return DaskExecutor(workers=workers)


# ---------------------------------------------------------------------- the driver
@dataclass
class StudyRun:
    """What :func:`run_study` did: counts, times, failures, the worst runs' series files."""

    out: Path
    planned: int
    skipped: int
    done: int = 0
    diverged: int = 0
    failed: list = field(default_factory=list)      # (key, diagnosis)
    wall_time_s: float = 0.0
    executor: str = ""
    series: dict = field(default_factory=dict)      # run key -> npz path
    interrupted: bool = False


def _batches(runs: list[PlannedRun], size: int) -> list[tuple[list, list]]:
    """Runs of one sample stay together (they share the nominal model and its feedforward table)."""
    by_sample = defaultdict(list)
    for r in runs:
        by_sample[r.sample].append(r)
    out, cur = [], []
    for group in by_sample.values():
        cur += group
        if len(cur) >= size:
            out.append(cur)
            cur = []
    if cur:
        out.append(cur)
    return [([r.spec for r in b], [r.key for r in b]) for b in out]


def batch_size(n_runs: int, workers: int) -> int:
    """Runs per batch (and per part): about eight batches per worker (balance), at most 16 runs
    (what a lost worker or Ctrl-C costs)."""
    return max(1, min(16, math.ceil(n_runs / max(1, 8 * max(1, workers)))))


def check_runs(study: Study, runs) -> None:
    """Refuse the study before anything runs if one of its runs would be refused: a path its
    robot cannot follow, or a controller that does not fit the robot and the path
    (``check_config_for_robot``: a feedback TD too slow for the path's fastest motor speed). Such
    a refusal does not depend on a seed, so as a failed row it would be retried by every resume.
    One check per controller, robot, path and tick (the nominal model's scales do not enter it).
    Raises ConfigError naming the study file, the key and the first sample that hits it."""
    from ..scenario.run import check_run, path_key

    seen = set()
    for r in runs:
        s = r.spec
        k = (s.controller, s.robot, path_key(s), s.tick)
        if k in seen:
            continue
        seen.add(k)
        try:
            check_run(s)
        except ConfigError as exc:
            varied = ", ".join(f"{f} = {v!r}" for f, v in r.factors.items())
            raise ConfigError(study.source, exc.key, exc.value,
                              f"{exc.expected} (sample {r.sample}, controller {r.controller}"
                              + (f"; its factors: {varied}" if varied else "") + ")") from None


def run_study(study: Study, out, *, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True, executor=None) -> StudyRun:
    """Run every run of ``study`` not yet stored in ``out/runs``; each batch's rows become one part
    as soon as the batch is back (so Ctrl-C or a killed study loses at most the batches under way).

    Returns a :class:`StudyRun`; :func:`adrcarm.study.runner.keep_worst_series` then reruns the worst
    runs of each controller with their time series.
    """
    out = Path(out)
    t_start = time.perf_counter()
    schema = row_schema(study)
    store = RunStore(out, schema)
    try:
        stored = store.stored_keys()
        todo, seen = [], set(stored)
        for r in study.runs:
            if r.key not in seen:
                seen.add(r.key)
                todo.append(r)
        res = StudyRun(out=out, planned=len({r.key for r in study.runs}), skipped=len(stored & {r.key for r in study.runs}))
        if not todo:
            res.wall_time_s = time.perf_counter() - t_start
            return res
        check_runs(study, todo)
        ex = executor or make_executor(workers, scheduler)
        res.executor = ex.description
        planned = {r.key: r for r in todo}
        factor_keys = [f.key for f in study.factors]
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(todo), desc=f"study {study.name}", unit="run", dynamic_ncols=True)

        try:
            bs = batch_size(len(todo), ex.workers)
            for (specs, keys), rows, error in ex.map_unordered(_batches(todo, bs)):
                if rows is None:  # the whole batch was lost (e.g. its workers kept dying)
                    res.failed += [(k, error) for k in keys]
                    rows = []
                part = []
                for row in rows:
                    p = planned[row["key"]]
                    if row["status"] == "failed":
                        res.failed.append((p.key, row["diagnosis"]))
                        continue
                    row.update(sample=p.sample, grid=p.grid, controller=p.controller, seed=p.seed)
                    row.update({k: p.factors.get(k) for k in factor_keys})
                    part.append(row)
                    res.done += 1
                    res.diverged += row["status"] == "diverged"
                store.write(part)
                if bar:
                    bar.update(len(keys))
                    bar.set_postfix_str(f"diverged {res.diverged}, failed {len(res.failed)}")
        except KeyboardInterrupt:
            res.interrupted = True
            raise
        finally:
            if bar:
                bar.close()
            if executor is None:
                ex.close()
        res.wall_time_s = time.perf_counter() - t_start
        return res
    except BaseException:
        store.close(discard_if_empty=True)  # stopped before any run was stored: leave no new folder
        raise
    finally:
        store.close()
