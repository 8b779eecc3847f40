"""`adrcarm reproduce --quick` end to end: every file, the summary.json schema, the numbers' sense."""

import json
import re

import numpy as np
import pytest

from adrcarm.cli import main
from adrcarm.metrics import TABLE3
from adrcarm.sim import SimResult

FIGURES = ("fig9", "fig10", "fig11", "fig12", "table3", "robustness", "cartesian_error")


def test_every_file_exists(quick_out):
    for name in FIGURES:
        for ext in ("png", "svg"):
            f = quick_out / f"{name}.{ext}"
            assert f.is_file() and f.stat().st_size > 1000, f
    assert (quick_out / "fig9.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for name in ("summary.md", "summary.json", "config.json"):
        assert (quick_out / name).is_file()
    runs = sorted((quick_out / "runs").glob("*.npz"))
    assert len(runs) >= 10
    assert not list(quick_out.parent.glob(".out.partial-*")), "the staging folder was left behind"


def test_summary_json_schema(quick_out):
    s = json.loads((quick_out / "summary.json").read_text())
    assert s["runs"], "no runs"
    for r in s["runs"]:
        assert r["experiment"] == "circle"
        assert r["plant"] in ("paper", "rigid")
        assert r["controller"] in ("adrc", "pi", "pi+ff", "adrc-leso", "adrc2")
        assert isinstance(r["w"], float)
        for key in ("joint_max_error_rad", "joint_rms_error_rad"):
            assert len(r[key]) == 6 and all(isinstance(x, float) for x in r[key])
        for key in ("cartesian_max_error_mm", "cartesian_rms_error_mm", "contour_max_error_mm"):
            assert isinstance(r[key], float) and r[key] >= 0
        # the contour error (distance to the path) never exceeds the error to the reference point
        assert r["contour_max_error_mm"] <= r["cartesian_max_error_mm"] + 1e-9
        assert r["cartesian_rms_error_mm"] <= r["cartesian_max_error_mm"] + 1e-12
    rep = s["repeatability"]
    assert rep["controller"] == "adrc" and rep["cycles"] == 3 and len(rep["t_mm"]) == 3
    t = np.array(rep["t_mm"])
    assert rep["delta_eq40_mm"] == pytest.approx(np.std(t, ddof=1), rel=1e-9)
    assert isinstance(rep["rp_iso9283_mm"], float)
    # what Eq. 40 gives for the paper's own Table 3 is reported beside its printed delta
    assert rep["paper"]["delta_eq40_of_table_mm"] == pytest.approx(np.std(TABLE3.t_mm, ddof=1), abs=1e-4)
    cases = {(r["case"], r["controller"]) for r in s["robustness"]}
    assert ("nominal", "adrc") in cases and ("nominal", "pi") in cases
    for r in s["robustness"]:
        assert set(r) >= {"case", "controller", "cartesian_max_error_mm"}


def test_summary_md_puts_the_paper_beside_ours(quick_out):
    md = (quick_out / "summary.md").read_text()
    for needle in ("Fig. 9", "Figs. 10-11", "Fig. 12", "Table 3", "Robustness", "0.015", "0.3", "0.0079",
                   "![Fig. 9](fig9.png)"):
        assert needle in md, needle


def test_saved_runs_load_and_replot(quick_out, tmp_path):
    f = quick_out / "runs" / "paper_adrc_w8.npz"
    res = SimResult.load(f)
    assert res.config["experiment"]["controller"] == "adrc"
    # the resolved scenario of the run, as `adrcarm show` would print it
    assert [c["kind"] for c in res.config["scenario"]["controllers"].values()] == ["adrc"]
    assert res.config["scenario"]["path"]["w"] == 8.0 and res.config["run_key"] == "paper_adrc_w8"
    assert res.meta["metrics"]["cartesian_max_error_mm"] > 0
    assert main(["plot", str(f), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "paper_adrc_w8_path.png").is_file()


def test_reproduce_reports_the_monte_carlo_beside_the_fixed_cases(quick_out):
    s = json.loads((quick_out / "summary.json").read_text())
    mc = s["robustness_mc"]
    assert mc["study"] == "robustness-mc" and mc["samples"] == 2
    assert set(mc["controllers"]) == {"adrc", "pi", "pi+ff", "adrc-leso"}
    for c, v in mc["controllers"].items():
        assert v["ok"] + v["diverged"] == v["planned"] == 2, c
        if v["ok"]:
            assert 0 < v["p50"] <= v["p95"] <= v["max"], c
    assert (quick_out / "robustness-mc" / "study.md").is_file()
    md = (quick_out / "summary.md").read_text()
    assert "Monte Carlo: 2 random cases per controller" in md and "robustness-mc/study.md" in md


def test_the_monte_carlo_runs_the_gains_file_of_the_fixed_cases(tmp_path):
    """reproduce --config: the Monte Carlo's controllers get the user's gains as the fixed cases
    do (without it, the study is the shipped one cut to its first samples)."""
    from adrcarm.experiments.paper import Plan
    from adrcarm.experiments.reproduce import mc_study
    from adrcarm.study import load_study

    plain = mc_study(Plan(quick=True))
    shipped = load_study("robustness-mc", samples=plain.samples, worst=1)
    assert [r.key for r in plain.runs] == [r.key for r in shipped.runs]
    gains = tmp_path / "gains.toml"
    gains.write_text("[adrc]\nbeta1 = 260.0\n[pi]\nbeta1 = 45.0\n")
    mine = mc_study(Plan(quick=True, controller_config=str(gains)))
    assert len(mine.runs) == len(plain.runs) and {r.controller for r in mine.runs} == {"adrc", "pi", "pi+ff", "adrc-leso"}
    for r in mine.runs:
        g = r.spec.controller.to_dict()
        assert g["beta1"] == (45.0 if r.controller.startswith("pi") else 260.0), (r.controller, g)
    assert not {r.key for r in mine.runs} & {r.key for r in plain.runs}


def test_summary_md_describes_the_circle_from_the_scenario_file(quick_out):
    """The circle's centre and the tool speeds come from the shipped points: A and C are opposite
    ends of a diameter (B is on its perpendicular bisector), so by hand the centre is their midpoint
    and the radius half their distance."""
    from adrcarm.scenario import load_scenario_dict

    A, _, C = (np.array(p) * 1e3 for p in load_scenario_dict("circle")[0]["path"]["points"])
    centre, radius = (A + C) / 2, np.linalg.norm(C - A) / 2
    md = (quick_out / "summary.md").read_text()
    assert f"is ({centre[0]:g}, {centre[1]:g}, {centre[2]:g}) mm, which we use" in md
    for w in (2.0, 8.0):                                   # the quick plan's speeds
        assert f"\n| {w:g} | {w * radius:g} | " in md


def test_summary_md_describes_the_monte_carlo_from_the_study(quick_out):
    from adrcarm.study import load_study

    study = load_study("robustness-mc")
    md = (quick_out / "summary.md").read_text()
    line = next(x for x in md.splitlines() if "drawn together" in x)
    for f in study.factors:
        assert f"`{f.key}`" in line
    assert f"the full study has {study.samples:,}" in line and study.sampler == "sobol" and "Sobol'" in line


def test_the_gains_sentence_names_what_a_gains_file_changes(tmp_path):
    from adrcarm.experiments import Plan
    from adrcarm.experiments.report import gains_phrase

    cfg = tmp_path / "gains.toml"
    cfg.write_text("[pi]\nzeta = 0.9\nbeta1 = 300.0\n")
    assert gains_phrase(Plan(quick=True).base("circle", controller="pi").spec()) == "Table 2 gains"
    plan = Plan(quick=True, controller_config=str(cfg))
    assert gains_phrase(plan.base("circle").spec(), str(cfg)) == "Table 2 gains"      # no [adrc] table
    text = gains_phrase(plan.base("circle", controller="pi").spec(), str(cfg))
    assert "zeta" in text and "beta1" in text and str(cfg) in text


def test_three_delta_row_is_three_times_delta(quick_out):
    md = (quick_out / "summary.md").read_text()
    row = lambda name: next(line for line in md.splitlines() if line.startswith(f"| {name} |"))
    delta = [float(x) for x in re.findall(r"\d+\.\d+", row("delta (Eq. 40)"))]
    three = [float(x) for x in re.findall(r"\d+\.\d+", row("3 delta"))]
    assert abs(three[0] - 3 * delta[0]) <= 2e-5         # ours (both printed to 5 decimals)
    assert abs(three[-1] - 3 * delta[-1]) <= 2e-5       # the paper's own table, Eq. 40
    assert three[-1] > 2.5 * delta[-1]


def test_the_unstable_table2_loops_are_flagged_first(quick_out):
    s = json.loads((quick_out / "summary.json").read_text())
    adrc, leso = s["stability"]["paper"]["adrc"], s["stability"]["rigid"]["adrc-leso"]
    # on the paper preset Table 2's ADRC is linearly stable, its current ripples at rest on every
    # joint, and without the sensor noise it still hunts on joints 2, 3 and 5
    assert adrc["flagged"] and all(j["spectral_radius"] < 1 and not j["linearly_unstable"] for j in adrc["joints"])
    assert all(j["hold_ripple_A"] > j["ripple_limit_A"] for j in adrc["joints"])
    assert [j["joint"] for j in adrc["joints"] if j["limit_cycling"]] == [2, 3, 5]
    assert all(j["hold_ripple_quiet_A"] > j["ripple_limit_A"] for j in adrc["joints"] if j["limit_cycling"])
    assert not leso["flagged"] and all(j["spectral_radius"] < 1 for j in leso["joints"])
    md = (quick_out / "summary.md").read_text()
    assert md.splitlines()[0].startswith("**WARNING: ADRC on the paper plant is limit-cycling at rest on joints 2-3, 5")
    assert md.splitlines()[0].strip("*") == s["warning"] and "## Stability" in md
