"""What a worker does with a batch of runs: build, simulate (together where they share a compiled call),
measure, and return one plain row per run."""

from __future__ import annotations

import math
import os
import socket
import time
from collections import defaultdict

from .rows import TIMING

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
    from ..analysis.diagnosis import diagnose
    from ..errors import SimulationDiverged
    from ..scenario.run import run_outcome, sim_config, sim_options
    from ..sim import simulate_batch

    idx = [m[0] for m in members]
    built = [m[1] for m in members]
    t0 = time.perf_counter()
    try:
        sims = simulate_batch([b[0] for b in built], [b[1] for b in built], [b[2] for b in built],
                              duration=[specs[i].duration for i in idx], options=sim_options(specs[idx[0]]),
                              configs=[sim_config(specs[i], keys[i], b[1]) for i, b in zip(idx, built)],
                              diagnose=diagnose)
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


