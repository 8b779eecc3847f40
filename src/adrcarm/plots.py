"""Figures of the reproduction (Figs. 9-12 and Table 3 of Cheng et al.) and of the robustness studies.

This is the only module of adrcarm that imports matplotlib. It never touches pyplot: every figure is
a :class:`matplotlib.figure.Figure` built directly (no global figure manager, no screen needed,
safe to use from several threads), and all styling is passed explicitly instead of through the
global ``rcParams``.

Every function takes plain numpy arrays and the small plot-input dataclasses below
(:class:`JointTrace`, :class:`PathTrace`, :class:`ErrorTrace`; a dict with the same keys is read
as one) -- no adrcarm objects -- and returns a ``Figure`` whose ``suptitle`` is the ``title`` passed in. Units follow the names: ``*_mm`` in millimetres,
``*_rad`` in radians, time in seconds.

Conventions
-----------
* Colours: the reference is always black dashed; a run whose label contains "ADRC" is blue, one
  whose label is/contains the word "PI" is orange; other runs take further colours (speed sweeps use
  a sequential colour map).
* Cartesian paths: tracking errors (0.01-0.3 mm) are invisible on a 20 mm circle, so the actual
  path is drawn as ``ref + k * (actual - ref)``. ``k`` is chosen by :func:`auto_magnification`
  (largest deviation about 15 % of the path extent, rounded *down* to 1, 2 or 5 x 10^m, never
  below 1), is shared by all runs of a figure, is stated in the legend title ("error x k") and is stored
  on the returned figure as ``fig.adrcarm_magnification``. ``magnify=1`` draws the true path.
* :func:`save_figure` writes ``<stem>.png`` (150 dpi) and ``<stem>.svg`` atomically.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.ticker import MaxNLocator
from matplotlib.transforms import blended_transform_factory

__all__ = [
    "JointTrace",
    "PathTrace",
    "ErrorTrace",
    "auto_magnification",
    "save_figure",
    "joint_tracking_figure",
    "cartesian_path_figure",
    "speeds_figure",
    "cartesian_error_figure",
    "repeatability_figure",
    "robustness_figure",
]

# --------------------------------------------------------------------------------------------
# plot inputs
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class JointTrace:
    """One run of a joint tracking figure: reference and actual angle [rad] (own time [s] optional)."""

    label: str
    q_ref: np.ndarray
    q: np.ndarray
    t: np.ndarray | None = None


@dataclass(frozen=True)
class PathTrace:
    """One run of a path figure: the actual tool path [mm] (its own reference [mm] optional)."""

    label: str
    xyz_mm: np.ndarray
    ref_xyz_mm: np.ndarray | None = None


@dataclass(frozen=True)
class ErrorTrace:
    """One run of a Cartesian error figure: the error norm or vector [mm], optional own time [s]
    and per-joint maximum errors [rad]."""

    label: str
    error_mm: np.ndarray
    t: np.ndarray | None = None
    joint_max_error_rad: np.ndarray | None = None


def _traces(runs, cls) -> list:
    """The runs as ``cls`` (a dict with its field names is converted; another key is an error)."""
    out = []
    names = {f.name for f in fields(cls)}
    for run in runs:
        if isinstance(run, cls):
            out.append(run)
        elif isinstance(run, Mapping) and set(run) <= names:
            out.append(cls(**run))
        else:
            keys = sorted(run) if isinstance(run, Mapping) else type(run).__name__
            raise ValueError(f"a plot run must be a {cls.__name__} (or a dict of {sorted(names)}), got {keys}")
    return out


# --------------------------------------------------------------------------------------------
# style
# --------------------------------------------------------------------------------------------

REF_COLOR = "black"
ADRC_COLOR = "#1f5fbf"
PI_COLOR = "#e07020"
_OTHER_COLORS = ["#2a9d5c", "#b03a8c", "#7b5cd6", "#8c6d31", "#17a2b8", "#c0392b", "#555555"]

SUPTITLE_SIZE = 13
TITLE_SIZE = 11
LABEL_SIZE = 10
TICK_SIZE = 9
LEGEND_SIZE = 9
LETTERS = "abcdefghijklmnopqrstuvwxyz"


def _new_figure(width: float, height: float, title: str) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained", facecolor="white")
    fig.suptitle(str(title), fontsize=SUPTITLE_SIZE, fontweight="bold")
    return fig


def _style(ax, *, grid: bool = True) -> None:
    ax.tick_params(labelsize=TICK_SIZE)
    if grid:
        ax.grid(True, color="#d0d0d0", linewidth=0.6, alpha=0.8)
        ax.set_axisbelow(True)
    for side in ("top", "right"):
        if side in ax.spines:
            ax.spines[side].set_visible(False)


def _label(ax, xlabel: str | None = None, ylabel: str | None = None, title: str | None = None):
    if xlabel is not None:
        ax.set_xlabel(xlabel, fontsize=LABEL_SIZE)
    if ylabel is not None:
        ax.set_ylabel(ylabel, fontsize=LABEL_SIZE)
    if title is not None:
        ax.set_title(title, fontsize=TITLE_SIZE, loc="left")


def _run_colors(labels: Sequence[str]) -> list[str]:
    """ADRC blue, PI orange, everything else (and repeats) from a further palette."""
    colors: list[str] = []
    used: set[str] = set()
    others = iter(_OTHER_COLORS * 10)
    for label in labels:
        low = str(label).lower()
        words = low.replace("-", " ").replace("(", " ").replace(")", " ").replace(",", " ").split()
        if "adrc" in low and ADRC_COLOR not in used:
            c = ADRC_COLOR
        elif "pi" in words and PI_COLOR not in used:
            c = PI_COLOR
        else:
            c = next(others)
        used.add(c)
        colors.append(c)
    return colors


def _sequential_colors(n: int) -> list:
    cmap = colormaps["viridis"]
    if n == 1:
        return [ADRC_COLOR]
    return [cmap(x) for x in np.linspace(0.05, 0.82, n)]


def _fmt_k(k: float) -> str:
    """A magnification as text: 200, 5000, 2x10^4 (mathtext)."""
    if k < 1e4:
        return f"{k:g}"
    exp = int(math.floor(math.log10(k) + 1e-9))
    mant = k / 10**exp
    mant_s = f"{mant:g}"
    return rf"$10^{{{exp}}}$" if mant_s == "1" else rf"${mant_s}\times10^{{{exp}}}$"


def _finite_max(*arrays) -> float:
    vals = [np.asarray(a, dtype=float).ravel() for a in arrays]
    vals = [v[np.isfinite(v)] for v in vals]
    vals = [v for v in vals if v.size]
    if not vals:
        return float("nan")
    return float(max(np.max(v) for v in vals))


def _no_data(ax, text: str = "no finite data") -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center",
            fontsize=LABEL_SIZE, color="#888888")


# --------------------------------------------------------------------------------------------
# saving
# --------------------------------------------------------------------------------------------

def save_figure(fig: Figure, path_stem: str | os.PathLike) -> list[Path]:
    """Write ``<path_stem>.png`` (150 dpi) and ``<path_stem>.svg``; return both paths.

    Each file is written to a temporary name in the target directory and then moved into place
    with ``os.replace`` (so a reader never sees a half-written file). The directory is created.
    A trailing ``.png``/``.svg`` on ``path_stem`` is ignored. Nothing is closed.
    """
    stem = Path(path_stem)
    if stem.suffix.lower() in (".png", ".svg"):
        stem = stem.with_suffix("")
    stem.parent.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for fmt, kwargs in (("png", {"dpi": 150}), ("svg", {})):
        final = Path(f"{stem}.{fmt}")
        fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
        try:
            with os.fdopen(fd, "wb") as fh:
                fig.savefig(fh, format=fmt, facecolor="white", **kwargs)
            os.replace(tmp, final)
        except BaseException:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
            raise
        written.append(final)
    return written


# --------------------------------------------------------------------------------------------
# Fig. 9: joint tracking
# --------------------------------------------------------------------------------------------

def joint_tracking_figure(t, runs: Sequence[Mapping], joint, title: str) -> Figure:
    """Fig. 9: joint reference/actual angle and tracking error, one column per run.

    ``t`` (N,) [s]; each run ``{"label": str, "q_ref": (N,), "q": (N,)}`` in rad (optionally its
    own ``"t"``). ``joint`` is only used in labels (pass the paper's number, e.g. 2). Row 1: angle
    [rad]; row 2: error ``q_ref - q`` in mrad (urad if all errors are below 1 mrad), with the
    same y-scale in every column. Panels are lettered down the columns like the paper:
    (a) run 1 angle, (b) run 1 error, (c) run 2 angle, (d) run 2 error, ...
    """
    runs = _traces(runs, JointTrace)
    if not runs:
        raise ValueError("joint_tracking_figure: no runs")
    ncol = len(runs)
    fig = _new_figure(4.6 * ncol + 0.6, 6.4, title)
    axes = fig.subplots(2, ncol, squeeze=False)
    colors = _run_colors([r.label for r in runs])
    qname = f"q{joint}" if isinstance(joint, (int, np.integer)) else str(joint)

    errors = []
    times = []
    for run in runs:
        tt = np.asarray(t if run.t is None else run.t, dtype=float).ravel()
        q_ref = np.asarray(run.q_ref, dtype=float).ravel()
        q = np.asarray(run.q, dtype=float).ravel()
        if not (tt.shape == q_ref.shape == q.shape):
            raise ValueError(f"run {run.label!r}: t, q_ref and q must have the same length "
                             f"(got {tt.shape}, {q_ref.shape}, {q.shape})")
        times.append(tt)
        errors.append(q_ref - q)
    emax = _finite_max(*[np.abs(e) for e in errors])
    if np.isfinite(emax) and 0 < emax < 1e-3:
        scale, unit = 1e6, "µrad"
    else:
        scale, unit = 1e3, "mrad"
    lim = 1.08 * emax * scale if np.isfinite(emax) and emax > 0 else 1.0

    for j, (run, tt, e, c) in enumerate(zip(runs, times, errors, colors)):
        label = str(run.label)
        ax_q, ax_e = axes[0, j], axes[1, j]
        q_ref = np.asarray(run.q_ref, dtype=float).ravel()
        q = np.asarray(run.q, dtype=float).ravel()
        ax_q.plot(tt, q, color=c, lw=2.0, label=f"{label} actual", zorder=2)
        ax_q.plot(tt, q_ref, color=REF_COLOR, ls="--", lw=1.2, label="reference", zorder=3)
        _style(ax_q)
        _label(ax_q, "time [s]", f"{qname} [rad]",
               f"({LETTERS[2 * j]}) {label}: joint {joint} tracking")
        ax_q.legend(fontsize=LEGEND_SIZE, loc="best", frameon=True, framealpha=0.9)

        ax_e.axhline(0.0, color="#999999", lw=0.8)
        ax_e.plot(tt, e * scale, color=c, lw=1.4, label=f"{label} error")
        ax_e.set_ylim(-lim, lim)
        _style(ax_e)
        _label(ax_e, "time [s]", f"error {qname}$_{{ref}}$ − {qname} [{unit}]",
               f"({LETTERS[2 * j + 1]}) {label}: tracking error")
        fin = np.isfinite(e)
        if fin.any():
            stats = (f"max |e| = {np.max(np.abs(e[fin])) * scale:.3g} {unit}\n"
                     f"RMS = {np.sqrt(np.mean(e[fin] ** 2)) * scale:.3g} {unit}")
            ax_e.text(0.98, 0.04, stats, transform=ax_e.transAxes, ha="right", va="bottom",
                      fontsize=TICK_SIZE, bbox=dict(boxstyle="round,pad=0.3", fc="white",
                                                    ec="#cccccc", alpha=0.9))
        else:
            _no_data(ax_e)
        ax_e.legend(fontsize=LEGEND_SIZE, loc="upper right", frameon=True, framealpha=0.9)
    return fig


# --------------------------------------------------------------------------------------------
# Figs. 10-12: Cartesian paths
# --------------------------------------------------------------------------------------------

_NICE = (1.0, 2.0, 5.0)


def auto_magnification(ref_xyz_mm, xyz_list, target_fraction: float = 0.15) -> float:
    """Error magnification so the largest deviation is about ``target_fraction`` of the extent.

    extent = largest side of the reference's bounding box; deviation = max over all runs and
    samples of ``|actual - ref|`` (Euclidean, NaNs ignored). The raw ratio
    ``target_fraction * extent / deviation`` is rounded down to 1, 2 or 5 x 10^m and is never
    below 1 (1 also when there is no finite or non-zero deviation). ``xyz_list`` items are (N,3)
    arrays, or ``(ref, actual)`` pairs for runs with their own reference.
    """
    ref = np.asarray(ref_xyz_mm, dtype=float)
    fin = np.all(np.isfinite(ref), axis=1)
    if not fin.any():
        return 1.0
    extent = float(np.max(np.ptp(ref[fin], axis=0)))
    dev = 0.0
    for item in xyz_list:
        r, a = (item if isinstance(item, tuple) else (ref, item))
        d = np.linalg.norm(np.asarray(a, dtype=float) - np.asarray(r, dtype=float), axis=1)
        d = d[np.isfinite(d)]
        if d.size:
            dev = max(dev, float(d.max()))
    if dev <= 0 or extent <= 0:
        return 1.0
    raw = target_fraction * extent / dev
    if raw <= 1:
        return 1.0
    exp = math.floor(math.log10(raw))
    best = 1.0
    for e in (exp - 1, exp, exp + 1):
        for m in _NICE:
            cand = m * 10.0**e
            if cand <= raw * (1 + 1e-9) and cand > best:
                best = cand
    return float(best)


def _paths_figure(ref_xyz_mm, runs, title, magnify, colors, name_fmt) -> Figure:
    ref = np.asarray(ref_xyz_mm, dtype=float)
    if ref.ndim != 2 or ref.shape[1] != 3:
        raise ValueError(f"ref_xyz_mm must be (N, 3), got {ref.shape}")
    runs = _traces(runs, PathTrace)
    pairs = []
    for run in runs:
        r = np.asarray(ref if run.ref_xyz_mm is None else run.ref_xyz_mm, dtype=float)
        a = np.asarray(run.xyz_mm, dtype=float)
        if a.shape != r.shape:
            raise ValueError(f"run {run.label!r}: xyz_mm {a.shape} does not match its "
                             f"reference {r.shape} (give the run its own 'ref_xyz_mm')")
        pairs.append((r, a))
    if isinstance(magnify, str):
        if magnify != "auto":
            raise ValueError(f"magnify must be 'auto' or a positive number, got {magnify!r}")
        k = auto_magnification(ref, pairs)
    else:
        k = float(magnify)
        if not (k > 0 and np.isfinite(k)):
            raise ValueError(f"magnify must be 'auto' or a positive number, got {magnify!r}")

    fig = _new_figure(10.0, 9.0, title)
    fig.adrcarm_magnification = k
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    axp = [fig.add_subplot(2, 2, i) for i in (2, 3, 4)]

    drawn = [(str(run.label), r, r + k * (a - r)) for run, (r, a) in zip(runs, pairs)]

    # (a) 3D
    ax3.plot(ref[:, 0], ref[:, 1], ref[:, 2], color=REF_COLOR, ls="--", lw=1.3, label="reference")
    for (label, _r, d), c in zip(drawn, colors):
        ax3.plot(d[:, 0], d[:, 1], d[:, 2], color=c, lw=1.6, label=name_fmt(label))
    fin = np.all(np.isfinite(ref), axis=1)
    if fin.any():
        p0 = ref[fin][0]
        ax3.scatter([p0[0]], [p0[1]], [p0[2]], color=REF_COLOR, s=22, marker="o", zorder=5)
        lo, hi = ref[fin].min(axis=0), ref[fin].max(axis=0)
        for (_l, _r, d) in drawn:
            fd = np.all(np.isfinite(d), axis=1)
            if fd.any():
                lo, hi = np.minimum(lo, d[fd].min(axis=0)), np.maximum(hi, d[fd].max(axis=0))
        centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-6) * 1.05
        ax3.set_xlim(centre[0] - half, centre[0] + half)
        ax3.set_ylim(centre[1] - half, centre[1] + half)
        ax3.set_zlim(centre[2] - half, centre[2] + half)
        ax3.set_box_aspect((1, 1, 1))
    ax3.tick_params(labelsize=TICK_SIZE - 1)
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax3.set_xlabel("x [mm]", fontsize=LABEL_SIZE)
    ax3.set_ylabel("y [mm]", fontsize=LABEL_SIZE)
    ax3.set_zlabel("z [mm]", fontsize=LABEL_SIZE)
    ax3.set_title("(a) 3D", fontsize=TITLE_SIZE, loc="left")
    for pane in (ax3.xaxis.pane, ax3.yaxis.pane, ax3.zaxis.pane):
        pane.set_facecolor((0.97, 0.97, 0.97, 1.0))
        pane.set_edgecolor("#cccccc")

    # (b)-(d) projections, equal aspect
    for ax, (i, j), name, letter in zip(axp, ((0, 1), (0, 2), (1, 2)), ("XOY", "XOZ", "YOZ"),
                                        "bcd"):
        ax.plot(ref[:, i], ref[:, j], color=REF_COLOR, ls="--", lw=1.3, label="reference",
                zorder=3)
        for (label, _r, d), c in zip(drawn, colors):
            ax.plot(d[:, i], d[:, j], color=c, lw=1.6, label=name_fmt(label), zorder=2)
        if fin.any():
            ax.plot([ref[fin][0, i]], [ref[fin][0, j]], "o", color=REF_COLOR, ms=4, zorder=4)
        ax.set_aspect("equal", adjustable="datalim")
        _style(ax)
        axn = "xyz"
        _label(ax, f"{axn[i]} [mm]", f"{axn[j]} [mm]", f"({letter}) {name} projection")
        ax.ticklabel_format(useOffset=False, style="plain")

    handles, labels = ax3.get_legend_handles_labels()
    ncols = len(labels) if len(labels) <= 5 else math.ceil(len(labels) / 2)
    fig.legend(handles, labels, loc="outside lower center", ncols=ncols, fontsize=LEGEND_SIZE,
               frameon=False, title=None if k == 1 else f"actual paths drawn as ref + {_fmt_k(k)}"
               f" × (actual − ref):  error ×{_fmt_k(k)}", title_fontsize=LEGEND_SIZE)
    return fig


def cartesian_path_figure(ref_xyz_mm, runs: Sequence[Mapping], title: str,
                          magnify="auto") -> Figure:
    """Figs. 10-11: end-point path, (a) 3D, (b) XOY, (c) XOZ, (d) YOZ projections.

    ``ref_xyz_mm`` (N,3) mm; runs ``{"label": str, "xyz_mm": (N,3)}`` (a run may carry its own
    ``"ref_xyz_mm"``). Actual paths are drawn as ``ref + k (actual - ref)``; ``magnify="auto"``
    picks ``k`` with :func:`auto_magnification` (common to all runs), a number forces it,
    ``magnify=1`` draws the true path. Returns the Figure; ``fig.adrcarm_magnification`` is ``k``.
    A dot marks the start of the reference.
    """
    runs = _traces(runs, PathTrace)
    colors = _run_colors([r.label for r in runs])
    return _paths_figure(ref_xyz_mm, runs, title, magnify, colors, lambda s: s)


def speeds_figure(ref_xyz_mm, runs: Sequence[Mapping], title: str, magnify="auto") -> Figure:
    """Fig. 12: one reference and several runs (labels like "w = 2 rad/s"), same four panels.

    Same inputs/conventions as :func:`cartesian_path_figure` (one common magnification stored in
    ``fig.adrcarm_magnification``); runs are coloured along a sequential colour map in the given
    order (pass them slowest first). Runs with a different sample count need their own
    ``"ref_xyz_mm"``.
    """
    runs = list(runs)
    colors = _sequential_colors(len(runs))
    return _paths_figure(ref_xyz_mm, runs, title, magnify, colors, lambda s: s)


# --------------------------------------------------------------------------------------------
# Cartesian error vs time
# --------------------------------------------------------------------------------------------

def cartesian_error_figure(t, runs: Sequence[Mapping], title: str, log_y="auto") -> Figure:
    """Cartesian error norm vs time [mm] for several runs, plus per-joint max errors if given.

    ``t`` (N,) [s]; runs ``{"label": str, "error_mm": (N,) norm or (N,3) vector}`` (optionally
    their own ``"t"`` and ``"joint_max_error_rad": (n,)``). ``log_y``: True, False, or "auto"
    (log when the largest error exceeds 30x the smallest run median). If any run has
    ``joint_max_error_rad`` a second, narrower panel shows them as grouped bars in mrad.
    """
    runs = _traces(runs, ErrorTrace)
    if not runs:
        raise ValueError("cartesian_error_figure: no runs")
    colors = _run_colors([r.label for r in runs])
    has_bars = any(r.joint_max_error_rad is not None for r in runs)
    if has_bars:
        fig = _new_figure(12.0, 4.8, title)
        ax, axb = fig.subplots(1, 2, width_ratios=[2.6, 1.0])
    else:
        fig = _new_figure(9.0, 4.8, title)
        ax, axb = fig.subplots(1, 1), None

    series = []
    for run in runs:
        tt = np.asarray(t if run.t is None else run.t, dtype=float).ravel()
        e = np.asarray(run.error_mm, dtype=float)
        if e.ndim == 2:
            e = np.linalg.norm(e, axis=1)
        e = e.ravel()
        if tt.shape != e.shape:
            raise ValueError(f"run {run.label!r}: t {tt.shape} and error {e.shape} differ")
        series.append((tt, e))

    if log_y == "auto":
        gmax = _finite_max(*[e for _, e in series])
        meds = [np.median(e[np.isfinite(e) & (e > 0)]) for _, e in series
                if np.any(np.isfinite(e) & (e > 0))]
        log_y = bool(meds) and np.isfinite(gmax) and gmax > 30 * min(meds)
    for run, (tt, e), c in zip(runs, series, colors):
        fin = np.isfinite(e)
        peak = f", max {np.max(e[fin]):.3g} mm" if fin.any() else ", no data"
        ax.plot(tt, e, color=c, lw=1.4, label=f"{run.label}{peak}")
    if log_y:
        ax.set_yscale("log", nonpositive="mask")
    else:
        ax.set_ylim(bottom=0)
    _style(ax)
    ax.grid(True, which="minor", color="#eeeeee", linewidth=0.4) if log_y else None
    _label(ax, "time [s]", "Cartesian error |p$_{ref}$ − p| [mm]",
           "(a) end-point error" if has_bars else None)
    ax.legend(fontsize=LEGEND_SIZE, loc="best", framealpha=0.9)
    if not np.isfinite(_finite_max(*[e for _, e in series])):
        _no_data(ax)

    if axb is not None:
        bar_runs = [(run, c) for run, c in zip(runs, colors)
                    if run.joint_max_error_rad is not None]
        n = max(len(np.asarray(r.joint_max_error_rad).ravel()) for r, _ in bar_runs)
        width = 0.8 / len(bar_runs)
        x = np.arange(n)
        for i, (run, c) in enumerate(bar_runs):
            v = np.full(n, np.nan)
            vals = np.asarray(run.joint_max_error_rad, dtype=float).ravel() * 1e3
            v[: vals.size] = vals
            pos = x - 0.4 + width * (i + 0.5)
            axb.bar(pos, np.nan_to_num(v, nan=0.0), width * 0.92, color=c, label=str(run.label))
            for p in pos[~np.isfinite(v)]:
                axb.text(p, 0, "×", ha="center", va="bottom", color=c, fontsize=LABEL_SIZE)
        axb.set_xticks(x, [f"J{i + 1}" for i in range(n)])
        _style(axb)
        axb.grid(False, axis="x")
        _label(axb, "joint", "max |joint error| [mrad]", "(b) per-joint max error")
        axb.legend(fontsize=LEGEND_SIZE, loc="best", framealpha=0.9)
    return fig


# --------------------------------------------------------------------------------------------
# Table 3 companion: repeatability
# --------------------------------------------------------------------------------------------

def repeatability_figure(points_mm, target_mm, t_mm, delta_mm: float, title: str) -> Figure:
    """Stopping points around the target (XY and XZ, in µm offsets) and t_i per cycle.

    ``points_mm`` (n,3) stopping points, ``target_mm`` (3,), ``t_mm`` (n,) distances (Eq. 39),
    ``delta_mm`` (Eq. 40). The dashed circle (radius 3 delta) is centred on the target; '+' marks
    the mean stopping point. Bottom panel: t_i per cycle with the mean and 3 delta lines.
    """
    pts = np.atleast_2d(np.asarray(points_mm, dtype=float))
    target = np.asarray(target_mm, dtype=float).ravel()
    t_i = np.asarray(t_mm, dtype=float).ravel()
    delta = float(delta_mm)
    off = (pts - target) * 1e3  # µm
    r3 = 3 * delta * 1e3

    fig = _new_figure(10.0, 8.0, title)
    gs = fig.add_gridspec(2, 2, height_ratios=[1.5, 1.0])
    ax_xy, ax_xz = fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[0, 1])
    ax_t = fig.add_subplot(gs[1, :])
    cyc = np.arange(1, len(off) + 1)
    cmap = colormaps["viridis"]
    fin = np.all(np.isfinite(off), axis=1)
    mean = off[fin].mean(axis=0) if fin.any() else np.full(3, np.nan)
    for ax, j, name, letter in ((ax_xy, 1, "y", "a"), (ax_xz, 2, "z", "b")):
        if np.isfinite(r3) and r3 > 0:
            ax.add_patch(Circle((0, 0), r3, fill=False, ls="--", ec="#666666", lw=1.1,
                                label=f"3δ = {r3:.3g} µm"))
        sc = ax.scatter(off[:, 0], off[:, j], c=cyc, cmap=cmap, s=36, edgecolors="white",
                        linewidths=0.5, zorder=3, label=f"stopping points (n = {len(off)})")
        ax.plot([0], [0], marker="*", color=REF_COLOR, ms=11, ls="none", zorder=4,
                label="target A")
        if np.all(np.isfinite(mean)):
            ax.plot([mean[0]], [mean[j]], marker="+", color="#c0392b", ms=12, mew=2, ls="none",
                    zorder=5, label="mean point")
        ext = _finite_max(np.abs(off[:, [0, j]]), [r3]) if fin.any() or np.isfinite(r3) else 1
        ext = 1.15 * (ext if np.isfinite(ext) and ext > 0 else 1.0)
        ax.set_xlim(-ext, ext)
        ax.set_ylim(-ext, ext)
        ax.set_aspect("equal", adjustable="box")
        ax.axhline(0, color="#bbbbbb", lw=0.6)
        ax.axvline(0, color="#bbbbbb", lw=0.6)
        _style(ax)
        _label(ax, "Δx [µm]", f"Δ{name} [µm]", f"({letter}) X{name.upper()} offsets from A")
        if letter == "a":
            ax.legend(fontsize=LEGEND_SIZE - 1, loc="best", framealpha=0.85)
    cb = fig.colorbar(sc, ax=[ax_xy, ax_xz], shrink=0.8, pad=0.02)
    cb.set_label("cycle", fontsize=LABEL_SIZE)
    cb.ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    cb.ax.tick_params(labelsize=TICK_SIZE)

    ct = np.arange(1, len(t_i) + 1)
    ax_t.bar(ct, np.nan_to_num(t_i * 1e3, nan=0.0), 0.7, color=[cmap(x) for x in
             np.linspace(0, 1, max(len(t_i), 1))][: len(t_i)], label="t$_i$ (Eq. 39)")
    for c in ct[~np.isfinite(t_i)]:
        ax_t.text(c, 0, "×", ha="center", va="bottom", fontsize=LABEL_SIZE)
    ft = t_i[np.isfinite(t_i)]
    if ft.size:
        ax_t.axhline(ft.mean() * 1e3, color=REF_COLOR, ls="--", lw=1.1,
                     label=f"mean t̄ = {ft.mean() * 1e3:.3g} µm")
    if np.isfinite(r3):
        ax_t.axhline(r3, color="#c0392b", ls=":", lw=1.4, label=f"3δ = {r3:.3g} µm")
    ax_t.set_xticks(ct)
    ax_t.set_xlim(0.3, len(t_i) + 0.7)
    _style(ax_t)
    ax_t.grid(False, axis="x")
    _label(ax_t, "cycle i", "t$_i$ [µm]", f"(c) distance to A per cycle, δ = {delta * 1e3:.3g} µm")
    ax_t.legend(fontsize=LEGEND_SIZE, loc="upper center", framealpha=0.9, ncols=3)
    ax_t.set_ylim(0, 1.45 * _finite_max(t_i * 1e3, [r3, 1e-9]))
    return fig


# --------------------------------------------------------------------------------------------
# robustness
# --------------------------------------------------------------------------------------------

def robustness_figure(cases: Sequence[str], values: Mapping[str, Sequence[float]], title: str,
                      ylabel: str = "max Cartesian error [mm]") -> Figure:
    """Grouped bars: one group per case, one bar per controller.

    ``values`` maps controller name -> one float per case; NaN (or inf) means the run diverged
    and is drawn as a red 'x' with "diverged". The y axis is logarithmic when the finite positive
    values span more than 30x.
    """
    cases = [str(c) for c in cases]
    names = list(values)
    if not names:
        raise ValueError("robustness_figure: no controllers")
    data = np.full((len(names), len(cases)), np.nan)
    for i, name in enumerate(names):
        v = np.asarray(values[name], dtype=float).ravel()
        if v.size != len(cases):
            raise ValueError(f"controller {name!r}: {v.size} values for {len(cases)} cases")
        data[i] = v
    colors = _run_colors(names)
    good = data[np.isfinite(data) & (data > 0)]
    log = good.size > 0 and good.max() / good.min() > 30

    fig = _new_figure(max(6.0, 1.1 * len(cases) * max(1, len(names)) / 2 + 3), 4.8, title)
    ax = fig.subplots(1, 1)
    x = np.arange(len(cases))
    width = 0.8 / len(names)
    trans = blended_transform_factory(ax.transData, ax.transAxes)
    small = data.size <= 30
    for i, (name, c) in enumerate(zip(names, colors)):
        pos = x - 0.4 + width * (i + 0.5)
        v = data[i]
        ok = np.isfinite(v)
        ax.bar(pos[ok], v[ok], width * 0.92, color=c, label=name, zorder=2)
        for p, y in zip(pos[ok], v[ok]):
            if small:
                ax.annotate(f"{y:.3g}", (p, y), xytext=(0, 2), textcoords="offset points",
                            ha="center", va="bottom", fontsize=TICK_SIZE - 1)
        for p in pos[~ok]:
            ax.plot([p], [0.04], marker="x", color="#c0392b", ms=9, mew=2, transform=trans,
                    zorder=4, clip_on=False)
            ax.text(p, 0.08, "diverged", transform=trans, rotation=90, ha="center",
                    va="bottom", fontsize=TICK_SIZE - 1, color="#c0392b")
    if log:
        ax.set_yscale("log")
        ax.set_ylim(good.min() / 4, good.max() * 4)
    elif good.size:
        ax.set_ylim(0, 1.18 * good.max())
    ax.set_xticks(x, cases, rotation=20 if max(map(len, cases), default=0) > 10 else 0,
                  ha="right" if max(map(len, cases), default=0) > 10 else "center")
    _style(ax)
    ax.grid(False, axis="x")
    _label(ax, "case", ylabel)
    if np.any(~np.isfinite(data)):
        ax.plot([], [], marker="x", color="#c0392b", ls="none", mew=2, label="diverged")
    handles, labels = ax.get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda i: labels[i] == "diverged")
    ax.legend([handles[i] for i in order], [labels[i] for i in order], fontsize=LEGEND_SIZE,
              loc="best", framealpha=0.9)
    return fig


# --------------------------------------------------------------------------------------------
# Study figures
# --------------------------------------------------------------------------------------------

__all__ += ["study_distribution_figure", "study_factors_figure", "study_sensitivity_figure"]

def _log_span(values, ratio: float = 10.0) -> bool:
    v = np.concatenate([np.asarray(x, dtype=float).ravel() for x in values]) if values else np.array([])
    v = v[np.isfinite(v) & (v > 0)]
    return v.size > 1 and v.max() / v.min() > ratio


def study_distribution_figure(values: Mapping[str, Sequence[float]], tolerance: float | None, xlabel: str,
                              title: str, diverged: Mapping[str, int] | None = None) -> Figure:
    """(a) Empirical CDF and (b) box plot of one metric per controller over a study's runs.

    ``values`` maps controller label -> the metric of its finished runs; ``diverged`` the number
    of its runs that diverged: they count as beyond every value, so a controller's ECDF tops out
    at its share of finished runs. ``tolerance`` (same unit) is drawn as a dotted line. Axes are
    logarithmic when the values span more than 10x.
    """
    names = list(values)
    if not names:
        raise ValueError("study_distribution_figure: no controllers")
    diverged = dict(diverged or {})
    data = [np.sort(np.asarray(values[n], dtype=float)[np.isfinite(np.asarray(values[n], dtype=float))])
            for n in names]
    colors = _run_colors(names)
    log = _log_span(data)
    fig = _new_figure(12.0, 4.8, title)
    ax, axb = fig.subplots(1, 2, width_ratios=[1.6, 1.0])
    for name, v, c in zip(names, data, colors):
        total = v.size + diverged.get(name, 0)
        if not total:
            continue
        extra = f", {diverged[name]} diverged" if diverged.get(name) else ""
        if v.size:
            ax.step(np.r_[v[0], v], np.r_[0.0, np.arange(1, v.size + 1) / total], where="post", color=c, lw=1.6,
                    label=f"{name} (n = {total}{extra})")
        else:
            ax.plot([], [], color=c, label=f"{name} (n = {total}{extra})")
    if tolerance is not None:
        ax.axvline(tolerance, color="#c0392b", ls=":", lw=1.4, label=f"tolerance {tolerance:g}")
    if log:
        ax.set_xscale("log")
    ax.set_ylim(0, 1.02)
    _style(ax)
    _label(ax, xlabel, "share of runs ≤ x", "(a) empirical CDF")
    ax.legend(fontsize=LEGEND_SIZE, loc="lower right", framealpha=0.9)
    if not any(v.size for v in data):
        _no_data(ax)
        _no_data(axb)
        return fig
    keep = [i for i, v in enumerate(data) if v.size]
    bp = axb.boxplot([data[i] for i in keep], positions=np.arange(len(keep)), widths=0.6, patch_artist=True,
                     showfliers=True, flierprops={"marker": ".", "markersize": 3, "alpha": 0.5},
                     medianprops={"color": "black", "lw": 1.2})
    for patch, i in zip(bp["boxes"], keep):
        patch.set_facecolor(colors[i])
        patch.set_alpha(0.55)
    axb.set_xticks(np.arange(len(keep)), [names[i] for i in keep],
                   rotation=20 if max(len(names[i]) for i in keep) > 8 else 0,
                   ha="right" if max(len(names[i]) for i in keep) > 8 else "center")
    if tolerance is not None:
        axb.axhline(tolerance, color="#c0392b", ls=":", lw=1.4)
    if log:
        axb.set_yscale("log")
    _style(axb)
    axb.grid(False, axis="x")
    _label(axb, None, xlabel, "(b) box plot (whiskers 1.5 IQR)")
    return fig


def study_factors_figure(factors: Sequence[Mapping], y: Mapping[str, Sequence[float]], ylabel: str,
                         title: str) -> Figure:
    """One scatter panel per factor: the metric of every finished run against the factor's value.

    ``factors``: ``{"label": str, "x": {controller label: values}, "categories": None | [str]}``
    (categorical factors are drawn at their category's position, spread a little);
    ``y``: controller label -> the metric, in the same order as each factor's ``x``.
    """
    factors = list(factors)
    if not factors:
        raise ValueError("study_factors_figure: no factors")
    names = list(y)
    colors = _run_colors(names)
    ncol = min(3, len(factors))
    nrow = math.ceil(len(factors) / ncol)
    fig = _new_figure(4.3 * ncol, 3.4 * nrow + 0.6, title)
    axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    log = _log_span([np.asarray(v, dtype=float) for v in y.values()])
    rng = np.random.default_rng(0)  # only spreads categorical points sideways
    for k, (ax, fac) in enumerate(zip(axes, factors)):
        cats = fac.get("categories")
        for name, c in zip(names, colors):
            x = np.asarray(fac["x"][name], dtype=object if cats else float)
            v = np.asarray(y[name], dtype=float)
            if cats:
                pos = {str(cv): i for i, cv in enumerate(cats)}
                x = np.array([pos[str(a)] for a in x], dtype=float) + rng.uniform(-0.15, 0.15, len(x))
            # thousands of points: rasterised inside the SVG, which stays small
            ax.plot(x, v, ".", ms=3.5, alpha=0.55, color=c, label=name if k == 0 else None, rasterized=len(x) > 500)
        if cats:
            ax.set_xticks(np.arange(len(cats)), cats)
        if log:
            ax.set_yscale("log")
        _style(ax)
        _label(ax, fac["label"], ylabel if k % ncol == 0 else None, f"({LETTERS[k]})")
    for ax in axes[len(factors):]:
        ax.set_visible(False)
    if names:
        fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=len(names),
                   fontsize=LEGEND_SIZE, markerscale=3)
    return fig


def study_sensitivity_figure(indices: Mapping[str, Mapping], method: str, title: str) -> Figure:
    """Global sensitivity indices per factor, grouped by controller, with confidence intervals.

    ``indices``: controller label -> ``{"names": [...], "S1": [...], "S1_conf": [...]`` and either
    ``"ST", "ST_conf"`` (``method="sobol"``) or ``"delta", "delta_conf"`` (``method="delta"``)}.
    """
    names = list(indices)
    if not names:
        raise ValueError("study_sensitivity_figure: no controllers")
    second = "ST" if method == "sobol" else "delta"
    panels = [("S1", "first-order index S1"), (second, "total index ST" if method == "sobol" else "delta (moment independent)")]
    factors = list(indices[names[0]]["names"])
    colors = _run_colors(names)
    fig = _new_figure(11.0, 1.2 + 0.55 * len(factors) * max(1, len(names)) ** 0.5 + 2.0, title)
    axes = fig.subplots(1, 2, sharey=True)
    y = np.arange(len(factors))
    h = 0.8 / len(names)
    for k, (ax, (key, text)) in enumerate(zip(axes, panels)):
        for i, (name, c) in enumerate(zip(names, colors)):
            v = np.array([np.nan if x is None else x for x in indices[name].get(key, [None] * len(factors))], float)
            e = np.array([np.nan if x is None else x for x in indices[name].get(f"{key}_conf", [None] * len(factors))], float)
            pos = y - 0.4 + h * (i + 0.5)
            ax.barh(pos, np.nan_to_num(v), h * 0.9, xerr=np.nan_to_num(e), color=c, alpha=0.85,
                    error_kw={"elinewidth": 0.9, "capsize": 2}, label=name)
        ax.axvline(0, color="#888888", lw=0.8)
        _style(ax)
        ax.grid(False, axis="y")
        _label(ax, text, None, f"({LETTERS[k]}) {key}")
    axes[0].set_yticks(y, factors)
    axes[0].invert_yaxis()
    axes[1].legend(fontsize=LEGEND_SIZE, loc="lower right", framealpha=0.9)
    return fig
