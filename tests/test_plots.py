"""Figures: structure (axes, units in labels, legends, titles), magnification, atomic saving."""

from __future__ import annotations

import re

import numpy as np
import pytest
from matplotlib.figure import Figure

from adrcarm import metrics, plots

UNIT = re.compile(r"\[(mm|rad|mrad|µrad|s|µm|-)\]")

# 20 mm diameter circle in a plane tilted about x, centred near the paper's point A
N = 400
T = np.linspace(0.0, np.pi, N)  # w = 2 rad/s -> one revolution in pi seconds
PHI = 2.0 * T
CENTRE = np.array([376.5, 0.0, 321.0])
REF = CENTRE + np.column_stack([10.0 * np.cos(PHI), 10.0 * np.sin(PHI) * np.cos(0.3),
                                10.0 * np.sin(PHI) * np.sin(0.3)])
# known radial perturbation of at most 0.01 mm (ADRC-like) and 0.3 mm (PI-like)
RADIAL = np.column_stack([np.cos(PHI), np.sin(PHI) * np.cos(0.3), np.sin(PHI) * np.sin(0.3)])
BUMP = np.sin(3 * PHI)


def actual(amplitude_mm):
    return REF + amplitude_mm * BUMP[:, None] * RADIAL


def title_of(fig):
    return fig.get_suptitle()


def has_legend(fig):
    return bool(fig.legends) or any(ax.get_legend() is not None for ax in fig.axes)


def plot_axes(fig):
    """Axes that hold data (not colour bars or tables)."""
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>" and not ax.tables]


def check_common(fig, title, n_axes):
    assert isinstance(fig, Figure)
    assert title in title_of(fig)
    axes = plot_axes(fig)
    assert len(axes) == n_axes
    for ax in axes:
        # stacked panels sharing an x axis label it once, below the lowest
        xlabel = ax.get_xlabel() or next((o.get_xlabel() for o in ax.get_shared_x_axes().get_siblings(ax)
                                          if o.get_xlabel()), "")
        labels = [xlabel, ax.get_ylabel()]
        if hasattr(ax, "get_zlabel"):
            labels.append(ax.get_zlabel())
        assert all(labels), f"empty axis label on {ax.get_title(loc='left')!r}"
        assert any(UNIT.search(s) for s in labels), labels
    assert has_legend(fig)


def joint_runs():
    q_ref = 0.5 * np.sin(T)
    return [
        {"label": "PI", "q_ref": q_ref, "q": q_ref - 0.005 * np.sin(3 * T)},
        {"label": "ADRC", "q_ref": q_ref, "q": q_ref - 2e-4 * np.sin(5 * T)},
    ]


def test_joint_tracking_figure():
    fig = plots.joint_tracking_figure(T, joint_runs(), 2, "Fig. 9 joint 2")
    check_common(fig, "Fig. 9 joint 2", 4)
    axes = np.array(fig.axes).reshape(2, 2)
    titles = [ax.get_title(loc="left") for ax in fig.axes]
    for letter in "abcd":
        assert any(t.startswith(f"({letter})") for t in titles)
    # error axes share their scale so PI and ADRC compare honestly
    assert axes[1, 0].get_ylim() == axes[1, 1].get_ylim()
    assert "mrad" in axes[1, 0].get_ylabel()


def test_joint_tracking_single_run_and_nan():
    run = joint_runs()[0]
    run["q"] = run["q"].copy()
    run["q"][:10] = np.nan
    fig = plots.joint_tracking_figure(T, [run], 2, "single")
    check_common(fig, "single", 2)


@pytest.mark.parametrize("amp, k", [(0.01, 200.0), (0.3, 10.0), (0.05, 50.0), (3.0, 1.0)])
def test_auto_magnification(amp, k):
    # extent 20 mm, max deviation amp -> raw 0.15*20/amp, rounded down to 1/2/5 x 10^m
    assert plots.auto_magnification(REF, [actual(amp)]) == pytest.approx(k)


def test_auto_magnification_degenerate():
    assert plots.auto_magnification(REF, [REF]) == 1.0
    assert plots.auto_magnification(REF, [np.full_like(REF, np.nan)]) == 1.0


NORMAL = np.array([0.0, -np.sin(0.3), np.cos(0.3)])  # of the tilted test circle (by construction)


def test_circle_errors_recover_known_radial_axial_and_along_errors():
    # a known error built from the circle's own geometry: radial bump, axial offset, a lead angle
    radial, axial, lead = 0.01 * BUMP, 0.004 * np.cos(PHI), 2e-4
    phi = PHI + lead
    act = CENTRE + (10.0 + radial)[:, None] * np.column_stack(
        [np.cos(phi), np.sin(phi) * np.cos(0.3), np.sin(phi) * np.sin(0.3)]) + axial[:, None] * NORMAL
    ce = metrics.circle_errors(REF, act)
    assert ce["radius_mm"] == pytest.approx(10.0, rel=1e-9)
    np.testing.assert_allclose(ce["centre_mm"], CENTRE, atol=1e-9)
    sign = np.sign(ce["normal"] @ NORMAL)
    assert abs(ce["normal"] @ NORMAL) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(ce["radial_mm"], radial, atol=1e-9)
    np.testing.assert_allclose(ce["axial_mm"], sign * axial, atol=1e-9)
    np.testing.assert_allclose(ce["along_mm"], 10.0 * lead, rtol=1e-6)  # ahead of the reference
    ok = np.isfinite(ce["angle_deg"])
    assert ok.sum() > 0.95 * N  # all moving; NaN only where the angle wraps
    np.testing.assert_allclose(ce["angle_deg"][ok], np.degrees(PHI[ok]) % 360, atol=1e-9)


def test_circle_errors_refuse_what_is_not_a_circle():
    line = np.column_stack([np.linspace(0, 20, N), np.zeros(N), np.zeros(N)])
    assert metrics.circle_errors(line, line) is None
    assert metrics.circle_errors(np.full((N, 3), 1.0), np.full((N, 3), 1.0)) is None  # standing still


def test_cartesian_path_figure_shows_the_error_where_it_lives():
    fig = plots.cartesian_path_figure(REF, [{"label": "ADRC", "xyz_mm": actual(0.01)}], "Fig. 10 ADRC")
    check_common(fig, "Fig. 10 ADRC", 4)
    assert fig.adrcarm_magnification == 1.0  # the path view is at true scale
    a, b, c, d = plot_axes(fig)
    assert "radial" in a.get_title(loc="left") and "axial" in b.get_title(loc="left") and "along" in c.get_title(loc="left")
    assert "µm" in a.get_ylabel() and "deg" in c.get_xlabel() and c.get_xlim() == (0, 360)
    # the mean line of (a) follows the known radial bump (10 µm peak) bin by bin
    x, y = a.lines[1].get_data()
    np.testing.assert_allclose(y, 10.0 * np.sin(3 * np.radians(x)), atol=0.2)
    assert d.get_aspect() == 1.0 and "true scale" in d.get_title(loc="left")
    # the table lists the peaks
    texts = [c.get_text().get_text() for c in _table(fig).get_celld().values()]
    assert "10" in texts and "ADRC" in texts


def _table(fig):
    return next(t for ax in fig.axes for t in ax.tables)


def test_cartesian_path_two_runs_and_nan():
    bad = actual(0.3)
    bad[50:60] = np.nan
    fig = plots.cartesian_path_figure(
        REF, [{"label": "ADRC", "xyz_mm": actual(0.01)}, {"label": "PI", "xyz_mm": bad}], "both")
    check_common(fig, "both", 4)
    assert "PI" in [c.get_text().get_text() for c in _table(fig).get_celld().values()]


def test_path_figure_of_a_line_falls_back_to_components():
    line = np.column_stack([np.linspace(0, 20, N), np.zeros(N), np.zeros(N)])
    act = line + [0.0, 0.002, 0.0]
    fig = plots.cartesian_path_figure(line, [{"label": "ADRC", "xyz_mm": act}], "line")
    check_common(fig, "line", 4)
    assert plot_axes(fig)[0].get_ylabel().startswith("x")


def test_speeds_figure():
    runs = [{"label": f"w = {w} rad/s", "xyz_mm": actual(0.005 * w)} for w in (2, 4, 6, 8)]
    # a run sampled differently brings its own reference
    runs.append({"label": "w = 10 rad/s", "xyz_mm": actual(0.05)[::2], "ref_xyz_mm": REF[::2]})
    fig = plots.speeds_figure(REF, runs, "Fig. 12 speeds")
    check_common(fig, "Fig. 12 speeds", 4)
    assert len(fig.legends[0].get_texts()) == 5
    with pytest.raises(ValueError):
        plots.speeds_figure(REF, [{"label": "x", "xyz_mm": REF[::2]}], "bad")


def test_cartesian_error_figure_one_panel_per_controller():
    e_pi = 0.3 * np.exp(-T) + 0.05
    e_adrc = 0.015 * np.exp(-T) + 0.002
    e_adrc[:3] = np.nan
    runs = [
        {"label": "PI (paper)", "error_mm": e_pi, "joint_max_error_rad": np.linspace(1e-3, 5e-3, 6)},
        {"label": "ADRC (paper)", "error_mm": e_adrc, "joint_max_error_rad": np.linspace(1e-4, 3e-4, 6)},
        {"label": "ADRC (rigid)", "error_mm": 0.5 * e_adrc, "joint_max_error_rad": np.linspace(1e-4, 2e-4, 6)},
    ]
    fig = plots.cartesian_error_figure(T, runs, "Cartesian error")
    check_common(fig, "Cartesian error", 3)  # PI, ADRC, bars
    pi, adrc, bars = plot_axes(fig)
    assert pi.get_title(loc="left").endswith("PI") and adrc.get_title(loc="left").endswith("ADRC")
    assert len(adrc.lines) == 2 and len(pi.lines) == 1  # both plants of ADRC share a panel
    assert pi.get_yscale() == adrc.get_yscale() == "linear"
    # each panel scaled to its own runs: ADRC's 17 µm is not flattened by PI's 350 µm
    assert adrc.get_ylim()[1] < 30 < pi.get_ylim()[1]
    # the bar legend sits below the bars, not on them
    leg = bars.get_legend()
    assert leg is not None and leg.get_bbox_to_anchor().y0 < bars.get_window_extent().y0
    one = plots.cartesian_error_figure(T, [{"label": "ADRC", "error_mm": e_adrc}], "one", log_y=True)
    check_common(one, "one", 1)
    assert one.axes[0].get_yscale() == "log"


def test_repeatability_figure():
    rng = np.random.default_rng(0)
    target = np.array([376.5, 0.0, 331.0])
    pts = target + rng.normal(0.0, 0.005, (20, 3))
    t_i = np.linalg.norm(pts - target, axis=1)
    fig = plots.repeatability_figure(pts, target, t_i, float(np.std(t_i, ddof=1)), "Table 3")
    check_common(fig, "Table 3", 3)
    assert "µm" in plot_axes(fig)[0].get_xlabel()


def test_robustness_figure():
    cases = ["nominal", "payload +50 %", "friction x2", "encoder delay"]
    values = {"ADRC": [0.01, 0.02, 0.015, np.nan], "PI": [0.3, 0.5, 0.9, 1.2]}
    fig = plots.robustness_figure(cases, values, "Robustness")
    check_common(fig, "Robustness", 1)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"  # spread 0.01 .. 1.2 > 30x
    assert any(t.get_text() == "diverged" for t in ax.texts)
    lin = plots.robustness_figure(["a"], {"ADRC": [1.0]}, "lin", ylabel="RMS error [mm]")
    assert lin.axes[0].get_yscale() == "linear"


def test_save_figure(tmp_path):
    fig = plots.robustness_figure(["a", "b"], {"ADRC": [1.0, 2.0], "PI": [2.0, 3.0]}, "save")
    out = plots.save_figure(fig, tmp_path / "sub" / "dir" / "fig_w2.5")
    assert [p.name for p in out] == ["fig_w2.5.png", "fig_w2.5.svg"]
    png, svg = out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert svg.stat().st_size > 0 and b"<svg" in svg.read_bytes()[:2000]
    assert sorted(p.name for p in png.parent.iterdir()) == ["fig_w2.5.png", "fig_w2.5.svg"]
    # overwriting works and still leaves no temp files
    plots.save_figure(fig, tmp_path / "sub" / "dir" / "fig_w2.5")
    assert len(list(png.parent.iterdir())) == 2


_SAVE_IN_A_NEW_PROCESS = """
import sys
import numpy as np
sys.path.insert(0, {src!r})
from adrcarm import metrics, plots
T = np.linspace(0.0, np.pi, 400)
fig = plots.cartesian_path_figure({ref!r}, [{{"label": "ADRC", "xyz_mm": {act!r}}}], "stable")
plots.save_figure(fig, {stem!r})
"""


def test_saved_figures_are_byte_stable_within_and_across_processes(tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    import adrcarm

    small_ref, small_act = REF[::8].round(6).tolist(), actual(0.01)[::8].round(6).tolist()
    fig = plots.cartesian_path_figure(np.array(small_ref), [{"label": "ADRC", "xyz_mm": np.array(small_act)}],
                                      "stable")
    a = plots.save_figure(fig, tmp_path / "a")
    b = plots.save_figure(fig, tmp_path / "b")
    src = str(Path(adrcarm.__file__).parents[1])
    code = _SAVE_IN_A_NEW_PROCESS.format(src=src, ref=small_ref, act=small_act, stem=str(tmp_path / "c"))
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120,
                   env={**os.environ, "PYTHONHASHSEED": "random"})
    for ext in ("png", "svg"):
        first = (tmp_path / f"a.{ext}").read_bytes()
        assert first == (tmp_path / f"b.{ext}").read_bytes(), ext
        assert first == (tmp_path / f"c.{ext}").read_bytes(), f"{ext} differs in a new process"
    assert b"<dc:date>" not in (tmp_path / "a.svg").read_bytes()
    assert [p.name for p in a] == ["a.png", "a.svg"]


def test_saved_figures_get_the_users_umask(tmp_path):
    import os

    fig = plots.robustness_figure(["a"], {"ADRC": [1.0]}, "mode")
    old = os.umask(0o022)
    try:
        png, svg = plots.save_figure(fig, tmp_path / "m")
        os.umask(0o027)
        png2, _ = plots.save_figure(fig, tmp_path / "n")
    finally:
        os.umask(old)
    assert png.stat().st_mode & 0o777 == 0o644 and svg.stat().st_mode & 0o777 == 0o644
    assert png2.stat().st_mode & 0o777 == 0o640
