"""A whole study end to end in this process: rows, the worst runs' series, study.md, summary.json, figures."""

import json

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
