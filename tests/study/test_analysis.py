"""The analysis against numbers it did not produce: hand-made rows and a function with known indices."""

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from adrcarm.study.analysis import distribution, paired, sensitivity
from adrcarm.study.design import Factor, build_design


def _study(factors, sampler, samples, seed=0, controllers=("a", "b"), tolerance=0.05):
    design = build_design(tuple(factors), sampler, samples, seed)
    runs = [SimpleNamespace(controller=c, sample=i) for i in range(len(design)) for c in controllers]
    return SimpleNamespace(factors=tuple(factors), sampler=sampler, design=design, metric="m", seed=seed,
                           controllers=tuple(controllers), tolerance=tolerance, runs=runs)


def _rows(study, f):
    rows = []
    for i, v in enumerate(study.design.values):
        for c in study.controllers:
            rows.append({"sample": i, "controller": c, "status": "ok", "m": f(c, v), **v})
    return pd.DataFrame(rows)


def test_quantiles_tolerance_and_diverged_runs_by_hand():
    st = _study([Factor("x", "uniform", (0.0, 1.0))], "lhs", 101)
    df = _rows(st, lambda c, v: 0.0)
    vals = np.arange(101) / 1000.0            # 0 ... 0.1 mm, p50 = 0.05, p95 = 0.095
    df.loc[df.controller == "a", "m"] = vals
    df.loc[df.controller == "b", "m"] = 2 * vals
    df.loc[(df.controller == "b") & (df["sample"] < 10), "status"] = "diverged"
    df.loc[(df.controller == "b") & (df["sample"] < 10), "m"] = math.nan
    d = distribution(st, df)
    assert d["a"]["p50"] == pytest.approx(0.05) and d["a"]["p95"] == pytest.approx(0.095)
    assert d["a"]["max"] == pytest.approx(0.1) and d["a"]["within_tolerance"] == pytest.approx(51 / 101)
    # b: 10 diverged runs count as outside the tolerance; quantiles over the 91 that finished
    assert d["b"]["diverged"] == 10 and d["b"]["ok"] == 91
    assert d["b"]["within_tolerance"] == pytest.approx(16 / 101)   # 2 * k / 1000 <= 0.05 for k = 10..25
    assert d["b"]["p50"] == pytest.approx(np.quantile(2 * vals[10:], 0.5))
    (p,) = paired(st, df)
    # a < b where both finished (k >= 10) and where b diverged (k < 10, including the tie at k = 0)
    assert p["first_better_share"] == pytest.approx(1.0)
    assert p["median_ratio_other_to_first"] == pytest.approx(2.0)


def _ishigami(x1, x2, x3, a=7.0, b=0.1):
    return np.sin(x1) + a * np.sin(x2) ** 2 + b * x3 ** 4 * np.sin(x1)


# the Ishigami function's indices (Ishigami & Homma 1990; Saltelli et al. 2008, a = 7, b = 0.1)
ISHIGAMI_S1 = [0.3139, 0.4424, 0.0]
ISHIGAMI_ST = [0.5576, 0.4424, 0.2437]


def test_sobol_indices_of_a_saltelli_design_match_the_ishigami_function():
    pi = math.pi
    fs = [Factor(k, "uniform", (-pi, pi)) for k in ("x1", "x2", "x3")]
    st = _study(fs, "saltelli", 1024, seed=1, controllers=("a",))
    df = _rows(st, lambda c, v: float(_ishigami(v["x1"], v["x2"], v["x3"])))
    s = sensitivity(st, df, "a")
    assert s["method"] == "sobol"
    np.testing.assert_allclose(s["S1"], ISHIGAMI_S1, atol=0.05)
    np.testing.assert_allclose(s["ST"], ISHIGAMI_ST, atol=0.05)


def test_first_order_indices_from_a_sobol_sample_match_the_ishigami_function():
    pi = math.pi
    fs = [Factor(k, "uniform", (-pi, pi)) for k in ("x1", "x2", "x3")]
    st = _study(fs, "sobol", 2048, seed=2, controllers=("a",))
    df = _rows(st, lambda c, v: float(_ishigami(v["x1"], v["x2"], v["x3"])))
    s = sensitivity(st, df, "a")
    assert s["method"] == "delta"
    np.testing.assert_allclose(s["S1"], ISHIGAMI_S1, atol=0.06)
    # the moment-independent delta ranks x3 (no first-order effect) last
    assert int(np.argmin(s["delta"])) == 2


def test_saltelli_indices_refused_when_a_run_is_missing():
    fs = [Factor("x", "uniform", (0.0, 1.0)), Factor("y", "uniform", (0.0, 1.0))]
    st = _study(fs, "saltelli", 16, controllers=("a",))
    df = _rows(st, lambda c, v: v["x"])
    df.loc[3, "status"] = "diverged"
    s = sensitivity(st, df, "a")
    assert "names" not in s and "need every run" in s["note"]
