"""Figures: structure (axes, units in labels, legends, titles), magnification, atomic saving."""

from __future__ import annotations

import re

import numpy as np
import pytest
from matplotlib.figure import Figure

from adrcarm import plots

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
    """Axes that hold data (not colour bars)."""
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]


def check_common(fig, title, n_axes):
    assert isinstance(fig, Figure)
    assert title in title_of(fig)
    axes = plot_axes(fig)
    assert len(axes) == n_axes
    for ax in axes:
        labels = [ax.get_xlabel(), ax.get_ylabel()]
        if hasattr(ax, "get_zlabel"):
            labels.append(ax.get_zlabel())
        assert all(labels), f"empty axis label on {ax.get_title()!r}"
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


def test_cartesian_path_figure():
    fig = plots.cartesian_path_figure(REF, [{"label": "ADRC", "xyz_mm": actual(0.01)}],
                                      "Fig. 10 ADRC")
    check_common(fig, "Fig. 10 ADRC", 4)
    assert fig.adrcarm_magnification == 200.0
    assert "error ×200" in fig.legends[0].get_title().get_text()
    for ax in fig.axes[1:]:
        assert ax.get_aspect() == 1.0
    true = plots.cartesian_path_figure(REF, [{"label": "PI", "xyz_mm": actual(0.3)}], "t",
                                       magnify=1)
    assert true.adrcarm_magnification == 1.0
    assert "×" not in true.legends[0].get_title().get_text()


def test_cartesian_path_two_runs_common_k_and_nan():
    bad = actual(0.3)
    bad[50:60] = np.nan
    fig = plots.cartesian_path_figure(
        REF, [{"label": "ADRC", "xyz_mm": actual(0.01)}, {"label": "PI", "xyz_mm": bad}], "both")
    check_common(fig, "both", 4)
    assert fig.adrcarm_magnification == 10.0


def test_speeds_figure():
    runs = [{"label": f"w = {w} rad/s", "xyz_mm": actual(0.005 * w)} for w in (2, 4, 6, 8)]
    # a run sampled differently brings its own reference
    runs.append({"label": "w = 10 rad/s", "xyz_mm": actual(0.05)[::2], "ref_xyz_mm": REF[::2]})
    fig = plots.speeds_figure(REF, runs, "Fig. 12 speeds")
    check_common(fig, "Fig. 12 speeds", 4)
    assert fig.adrcarm_magnification == 50.0  # 0.15*20/0.05 = 60 -> 50
    with pytest.raises(ValueError):
        plots.speeds_figure(REF, [{"label": "x", "xyz_mm": REF[::2]}], "bad")


def test_cartesian_error_figure():
    e_pi = 0.3 * np.exp(-T) + 0.05
    e_adrc = 0.015 * np.exp(-T) + 0.002
    e_adrc[:3] = np.nan
    runs = [
        {"label": "PI", "error_mm": e_pi, "joint_max_error_rad": np.linspace(1e-3, 5e-3, 6)},
        {"label": "ADRC", "error_mm": e_adrc, "joint_max_error_rad": np.linspace(1e-4, 3e-4, 6)},
    ]
    fig = plots.cartesian_error_figure(T, runs, "Cartesian error")
    check_common(fig, "Cartesian error", 2)
    assert fig.axes[0].get_yscale() == "log"
    one = plots.cartesian_error_figure(T, [{"label": "ADRC", "error_mm": e_adrc}], "one",
                                       log_y=False)
    check_common(one, "one", 1)
    assert one.axes[0].get_yscale() == "linear"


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
