"""A whole study end to end in this process: rows, the worst runs' series, study.md, summary.json, figures."""

import json
import os
import stat

import numpy as np
import pandas as pd

from adrcarm.sim import SimResult
from adrcarm.study import load_study, run


def test_study_writes_report_and_the_worst_series_redraws_the_metric(write_study, tmp_path):
    out = tmp_path / "out"
    study = load_study(write_study(samples=3, controllers=("pi",), worst=1))
    s = run(study, out, workers=0, progress=False)
    df = pd.read_parquet(out / "runs")
    assert len(df) == 3 and (df["status"] == "ok").all()
    worst = df.loc[df["cartesian_max_error_mm"].idxmax()]
    (w,) = s["worst"]["pi"]
    assert w["key"] == worst["key"] and w["sample"] == worst["sample"]
    # the rerun with its series kept reproduces the stored metric, and the saved series holds its maximum
    res = SimResult.load(out / w["series"])
    err_mm = np.linalg.norm(res["x_meas"] - res["x_ref"], axis=1) * 1e3
    assert err_mm.max() == worst["cartesian_max_error_mm"]
    assert res.meta["metrics"]["cartesian_max_error_mm"] == worst["cartesian_max_error_mm"]
    summary = json.loads((out / "summary.json").read_text())
    d = summary["controllers"]["pi"]
    assert d["max"] == worst["cartesian_max_error_mm"] and d["ok"] == 3
    assert d["p50"] == float(np.quantile(df["cartesian_max_error_mm"], 0.5))
    md = (out / "study.md").read_text()
    assert "## Worst runs" in md and w["series"] in md
    for name in ("study_distribution", "study_factors", "study_worst_pi"):
        assert (out / f"{name}.png").stat().st_size > 0 and (out / f"{name}.svg").stat().st_size > 0
    # every file has the mode of the user's umask (not a temporary file's 0600)
    umask = os.umask(0)
    os.umask(umask)
    files = [p for p in out.rglob("*") if p.is_file()]
    assert {p.name for p in files} >= {"summary.json", "study.md", "study_distribution.png"}
    for p in files:
        assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask, p


def test_a_diverged_run_is_a_row_with_its_diagnosis_not_a_crash(write_study, tmp_path):
    p = write_study(samples=1, controllers=("pi",), worst=2, factors='"plant.loads.0.torque.1" = [0.0, 1.0e6]')
    text = p.read_text().replace("[set]\n", "[set]\n" + '"plant.loads" = [{ kind = "pulse", t0 = 0.05, width = 0.1, '
                                 'torque = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] }]\n')
    p.write_text(text)
    out = tmp_path / "out"
    s = run(load_study(p), out, workers=0, progress=False)
    df = pd.read_parquet(out / "runs").set_index("plant.loads.0.torque.1")
    assert df.loc[0.0, "status"] == "ok" and df.loc[1e6, "status"] == "diverged"
    assert "diverged at t = " in df.loc[1e6, "diagnosis"] and np.isnan(df.loc[1e6, "cartesian_max_error_mm"])
    d = s["controllers"]["pi"]
    # the diverged run counts as outside the tolerance: the share is over both runs
    assert d["diverged"] == 1 and d["ok"] == 1
    assert d["within_tolerance"] == (df.loc[0.0, "cartesian_max_error_mm"] <= 0.05) / 2
    first, second = s["worst"]["pi"]
    assert first["status"] == "diverged" and first["series"] is not None and second["series"] is not None
    assert "diverged: simulation diverged" in (out / "study.md").read_text()
    # the diverged run's series: what led up to it, ending at the divergence the diagnosis names
    res = SimResult.load(out / first["series"])
    t_div = float(df.loc[1e6, "diagnosis"].split("diverged at t = ")[1].split(" ")[0])
    assert t_div - 1.001e-3 <= res.time[-1] <= t_div and np.isfinite(res["q"]).all()   # saved every 1 ms
    assert res["x_meas"].shape == res["x_ref"].shape == (len(res.time), 3)
    assert (out / "study_worst_pi.png").stat().st_size > 0
