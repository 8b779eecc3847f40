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
while its LocalCluster starts (:func:`~adrcarm.study.executors._start_local_cluster`: the start runs in a thread of its
own, so this one stays interruptible, and is stopped at once); the worker processes start with
SIGINT blocked and then ignore it (:class:`~adrcarm.study._dask_worker.StudyWorker`).
"""


from __future__ import annotations

import math
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ConfigError
from .executors import make_executor
from .rows import row_schema
from .spec import PlannedRun, Study
from .store import RunStore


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


def batch_size(n_runs: int, workers: int, most: int = 16) -> int:
    """Runs per batch (and per part): about eight batches per worker (balance), at most ``most``
    runs (what a lost worker or Ctrl-C costs)."""
    return max(1, min(most, math.ceil(n_runs / max(1, 8 * max(1, workers)))))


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
