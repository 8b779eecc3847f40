"""``adrcarm study``: plan, run (resuming), keep the worst runs' series, analyse, write the report."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .driver import StudyRun, run_study
from .executors import make_executor
from .load import load_study
from .spec import Study

__all__ = ["run", "keep_worst_series", "worst_runs", "robustness_mc"]

#: the worst runs' series are saved at this period (metrics were computed at the full tick rate)
SERIES_PERIOD = 1e-3


class LazyExecutor:
    """The executor, started on first use (a study that is already complete starts no cluster)."""

    def __init__(self, workers, scheduler):
        self._args = (workers, scheduler)
        self._ex = None

    def get(self):
        if self._ex is None:
            self._ex = make_executor(*self._args)
        return self._ex

    @property
    def workers(self):
        return self.get().workers

    @property
    def description(self):
        return self.get().description

    def map_unordered(self, batches, fn=None):
        return self.get().map_unordered(batches, fn)

    def close(self):
        if self._ex is not None:
            self._ex.close()


def worst_runs(study: Study, df) -> dict[str, list[dict]]:
    """The ``study.worst`` worst runs of each controller: diverged first, then by the metric."""
    import numpy as np

    out = {}
    for c in study.controllers:
        sub = df[df["controller"] == c].copy()
        sub["_rank"] = np.where(sub["status"] == "diverged", np.inf, sub[study.metric].astype(float))
        sub = sub.sort_values(["_rank", "sample"], ascending=[False, True], kind="stable").head(study.worst)
        out[c] = sub.drop(columns="_rank").to_dict("records")
    return out


def series_path(out: Path, key: str) -> Path:
    return Path(out) / "series" / f"{key[:16]}.npz"


def keep_worst_series(study: Study, out: Path, worst: dict, executor) -> dict[str, Path]:
    """Rerun the worst runs with their time series kept (``out/series/<key>.npz``: every 1 ms and the
    tick of the largest Cartesian error; a diverged run's series ends where it diverged); a series
    already saved is not rerun. Returns key -> file."""
    from ..sim import SimResult

    by_key = {r.key: r for r in study.runs}
    files, todo = {}, []
    for rows in worst.values():
        for row in rows:
            p = series_path(out, row["key"])
            if p.exists():
                files[row["key"]] = p
            elif row["status"] in ("ok", "diverged"):
                todo.append(by_key[row["key"]])
    if not todo:
        return files
    batches = [([r.spec], [r.key]) for r in todo]
    for (specs, keys, _), rows, error in executor.map_unordered([(s, k, True) for s, k in batches]):
        if rows is None or rows[0].get("result") is None:
            continue
        res = rows[0]["result"]
        dt = float(res.time[1] - res.time[0]) if len(res.time) > 1 else SERIES_PERIOD
        every = max(1, int(round(SERIES_PERIOD / dt)))
        idx = np.arange(0, len(res.time), every)
        if "x_meas" in res and "x_ref" in res:  # keep the instant of the largest error: the redraw shows the metric
            idx = np.union1d(idx, np.argmax(np.linalg.norm(res["x_meas"] - res["x_ref"], axis=1)))
        metrics = {k: v for k, v in rows[0].items() if k not in ("result", "worker")}
        saved = SimResult(time=res.time[idx], signals={k: v[idx] for k, v in res.signals.items()},
                          config=res.config, meta={**res.meta, "metrics": metrics, "saved_every_s": every * dt})
        files[keys[0]] = saved.save(series_path(out, keys[0]))
    return files


def run(study_or_path, out, *, workers: int | None = None, scheduler: str | None = None,
        progress: bool = True, samples: int | None = None, worst: int | None = None) -> dict:
    """Run a study end to end into ``out``: rows (resuming), worst series, figures and reports.

    ``samples`` and ``worst`` override the file's (for a study given by file or name). Returns the
    summary (as written to ``out/summary.json``).
    """
    from .analysis import analyse

    from .history import HistoryMatch, run_history_match

    t0 = time.perf_counter()
    study = study_or_path if isinstance(study_or_path, (Study, HistoryMatch)) else load_study(study_or_path, samples=samples, worst=worst)
    if isinstance(study, HistoryMatch):
        return run_history_match(study, out, workers=workers, scheduler=scheduler, progress=progress)
    t_plan = time.perf_counter() - t0
    out = Path(out)
    ex = LazyExecutor(workers, scheduler)
    if scheduler:
        ex.get()  # a wrong address stops here, before anything is written
    try:
        result: StudyRun = run_study(study, out, progress=progress, executor=ex)
        from .store import RunStore
        from .rows import row_schema

        with RunStore(out, row_schema(study)) as store:
            df = store.read()
        df = df[df["key"].isin({r.key for r in study.runs})].drop_duplicates("key")
        worst = worst_runs(study, df) if study.worst else {}
        series = keep_worst_series(study, out, worst, ex) if worst else {}
    finally:
        ex.close()
    result.series = series
    timings = {"plan_s": t_plan, "runs_s": result.wall_time_s, "total_s": time.perf_counter() - t0}
    return analyse(study, out, df, worst, result, timings)


def robustness_mc(out, *, samples: int | None = 64, workers: int | None = None, scheduler: str | None = None,
                  progress: bool = False, worst: int | None = None) -> dict:
    """The shipped Monte Carlo of the paper's robustness claim (``data/studies/robustness-mc.toml``).

    ``samples`` (default 64, the quick version ``adrcarm reproduce`` reports; None: the file's
    1,000) are the first points of the same Sobol' sequence, so a quick run's rows are a subset of
    the full study's. Writes ``runs/``, ``summary.json``, ``study.md`` and the figures into ``out``
    and returns the summary: ``summary["controllers"][name]`` has ``p50, p95, p99, max`` of the
    maximum Cartesian error [mm], ``within_tolerance`` (share of runs within
    ``summary["tolerance"]`` mm), ``ok``, ``diverged``; ``summary["paired"]`` the paired comparison.
    ``worst`` overrides the file's 3 redrawn runs per controller.
    """
    return run("robustness-mc", out, samples=samples, workers=workers, scheduler=scheduler, progress=progress,
               worst=worst)
