"""``adrcarm reproduce`` and ``adrcarm run``: execute scenarios, write figures, data and summaries.

Output is built in a temporary folder beside ``out`` and moved in only when everything
succeeded, so a failed or interrupted run leaves nothing half-written in ``out``.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from ..errors import AdrcarmError, ConfigError
from ..sim import SimResult
from . import paper as P
from .report import summary_json, summary_markdown
from .scenario import Run, Scenario, run_scenario


def _worker(s: Scenario) -> Run:
    return run_scenario(s)


def execute(scens: list[Scenario], workers: int = 2, progress: bool = True) -> dict[str, Run]:
    """Run scenarios (in ``workers`` processes); returns runs by scenario key."""
    scens = P.unique(scens)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(scens), desc="adrcarm", unit="run", dynamic_ncols=True)
    runs: dict[str, Run] = {}
    # longest first, so the 20-cycle run does not start last
    order = sorted(scens, key=lambda s: -s.cycles / s.w)
    try:
        if workers <= 1 or len(order) == 1:
            for s in order:
                runs[s.key()] = run_scenario(s)
                if bar:
                    bar.set_postfix_str(s.key())
                    bar.update()
        else:
            import multiprocessing as mp

            ctx = mp.get_context("fork") if hasattr(os, "fork") else mp.get_context()
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                futs = {pool.submit(_worker, s): s for s in order}
                for f in as_completed(futs):
                    s = futs[f]
                    runs[s.key()] = f.result()
                    if bar:
                        bar.set_postfix_str(s.key())
                        bar.update()
    finally:
        if bar:
            bar.close()
    return runs


class _Staging:
    """A temporary folder beside ``out``; ``commit()`` moves its files into ``out``."""

    def __init__(self, out: Path):
        self.out = Path(out)
        if self.out.exists() and not self.out.is_dir():
            raise ConfigError(None, "--out", str(out), "a folder (this path is a file)")
        parent = self.out.resolve().parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.partial-", dir=parent))
        except OSError as exc:
            raise ConfigError(None, "--out", str(out), f"a folder adrcarm can write ({exc.strerror})") from None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
        return False

    def commit(self) -> list[Path]:
        self.out.mkdir(parents=True, exist_ok=True)
        moved = []
        for src in sorted(self.tmp.rglob("*")):
            if src.is_file():
                dst = self.out / src.relative_to(self.tmp)
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.replace(src, dst)
                moved.append(dst)
        shutil.rmtree(self.tmp, ignore_errors=True)
        return moved


def _save_figs(figs: dict, folder: Path) -> list[str]:
    from .. import plots

    files = []
    for name, fig in figs.items():
        files += [str(p.name) for p in plots.save_figure(fig, folder / name)]
    return files


#: saved time series keep one sample per millisecond (metrics are computed at the full 5 kHz)
SAVE_PERIOD = 1e-3


def _save_runs(runs: dict[str, Run], folder: Path, csv: bool = False) -> None:
    (folder / "runs").mkdir(parents=True, exist_ok=True)
    for key, run in runs.items():
        res = run.result
        dt = float(res.time[1] - res.time[0]) if len(res.time) > 1 else SAVE_PERIOD
        every = max(1, int(round(SAVE_PERIOD / dt)))
        saved = SimResult(time=res.time[::every], signals={k: v[::every] for k, v in res.signals.items()},
                          config=res.config, meta={**res.meta, "metrics": run.metrics,
                                                   "saved_every_s": every * dt})
        saved.save(folder / "runs" / f"{key}.npz")
        if csv:
            saved.to_csv(folder / "runs" / f"{key}.csv")


def _resolved_config(runs: dict[str, Run], plan: P.Plan) -> dict:
    from .scenario import _robot

    robot = _robot(plan.robot)
    return {
        "plan": {"quick": plan.quick, "speeds": list(plan.speeds), "w_main": plan.w_main,
                 "cycles": plan.cycles, "dwell": plan.dwell, "controller_config": plan.controller_config},
        "robot": {"name": robot.name, "source": str(robot.source)},
        "runs": {k: r.result.config for k, r in runs.items()},
    }


def reproduce(out, quick: bool = False, workers: int = 2, controller_config: str | None = None,
              progress: bool = True) -> dict:
    """Every experiment of the paper; writes figures, summaries, raw data and configuration."""
    plan = P.Plan(quick=quick, controller_config=controller_config)
    _validate_config(controller_config)
    t0 = time.perf_counter()
    with _Staging(out) as st:
        runs = execute(P.reproduce_scenarios(plan), workers=workers, progress=progress)
        t1 = time.perf_counter()
        sections = render_all(runs, plan, st.tmp)
        t2 = time.perf_counter()
        summary = summary_json(runs, sections, plan)
        summary["wall_time_s"] = t2 - t0
        summary["timings_s"] = {"simulate_and_measure": t1 - t0, "figures": t2 - t1,
                                "simulated_time": sum(float(r.result.time[-1]) for r in runs.values())}
        (st.tmp / "summary.json").write_text(json.dumps(summary, indent=2, default=_jd))
        (st.tmp / "summary.md").write_text(summary_markdown(summary, sections, plan))
        (st.tmp / "config.json").write_text(json.dumps(_resolved_config(runs, plan), indent=2, default=_jd))
        _save_runs(runs, st.tmp)
        st.commit()
    return summary


def render_all(runs: dict[str, Run], plan: P.Plan, folder: Path) -> dict:
    """Figures of every experiment into ``folder``; returns their numbers by section."""
    get = lambda s: runs[s.key()]
    sec = {}
    figs, sec["fig9"] = P.render_fig9([get(s) for s in P.scenarios("fig9", plan)])
    files = _save_figs(figs, folder)
    for name in ("fig10", "fig11"):
        figs, sec[name] = P.render_path(get(P.scenarios(name, plan)[0]), name)
        files += _save_figs(figs, folder)
    figs, sec["fig12"] = P.render_fig12([get(s) for s in P.scenarios("fig12", plan)])
    files += _save_figs(figs, folder)
    figs, sec["table3"] = P.render_table3(get(P.scenarios("table3", plan)[0]))
    files += _save_figs(figs, folder)
    figs, sec["robustness"] = P.render_robustness([get(s) for s in P.scenarios("robustness", plan)], plan)
    files += _save_figs(figs, folder)
    err_runs = [get(plan.base(controller=c, plant=p)) for p in ("paper", "rigid") for c in P.COMPARED]
    files += _save_figs(P.render_errors(err_runs, f"Cartesian error along the circle, w = {plan.w_main:g} rad/s",
                                        "cartesian_error"), folder)
    sec["files"] = files
    return sec


def run_one(experiment: str, out, controller: str | None = None, w: float | None = None,
            plant: str | None = None, controller_config: str | None = None, quick: bool = False,
            workers: int = 2, progress: bool = True, csv: bool = True) -> dict:
    """One experiment (``adrcarm run``): its runs, its figure and a summary of its numbers."""
    plan = P.Plan(quick=quick, controller_config=controller_config)
    _validate_config(controller_config)
    scens = P.scenarios(experiment, plan, controller=controller, w=w, plant=plant)
    with _Staging(out) as st:
        runs = execute(scens, workers=workers, progress=progress)
        lst = [runs[s.key()] for s in scens]
        if experiment == "fig9":
            figs, nums = P.render_fig9(lst)
        elif experiment in ("fig10", "fig11"):
            figs, nums = P.render_path(lst[0], experiment)
        elif experiment == "fig12":
            figs, nums = P.render_fig12(lst)
        elif experiment == "table3":
            figs, nums = P.render_table3(lst[0])
        elif experiment == "robustness":
            figs, nums = P.render_robustness(lst, plan)
        else:  # "circle": the error along the path and the path itself
            figs = P.render_errors(lst, f"Cartesian error, {lst[0].scenario.key()}", "cartesian_error")
            figs.update(P.render_path(lst[0], "path")[0])
            nums = lst[0].metrics
        files = _save_figs(figs, st.tmp)
        summary = {"experiment": experiment, "numbers": nums, "files": files,
                   "runs": [r.metrics for r in lst]}
        (st.tmp / "summary.json").write_text(json.dumps(summary, indent=2, default=_jd))
        (st.tmp / "config.json").write_text(json.dumps(_resolved_config(runs, plan), indent=2, default=_jd))
        _save_runs(runs, st.tmp, csv=csv)
        st.commit()
    return summary


def _validate_config(path):
    """Load both controller kinds from the file once, before anything runs."""
    if path is None:
        return
    from ..control import load_controller_config

    if not Path(path).is_file():
        raise ConfigError(path, "--config", str(path), "an existing controller TOML file")
    for kind in ("adrc", "pi", "adrc2"):
        load_controller_config(path, kind)


def _jd(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, float) and not np.isfinite(o):
        return None
    return str(o)


__all__ = ["AdrcarmError", "execute", "render_all", "reproduce", "run_one"]
