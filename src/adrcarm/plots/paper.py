"""The paper's figures: joint tracking (Fig. 9), Cartesian paths and errors (Figs. 10-12), repeatability
(Table 3) and the robustness bars."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.ticker import MaxNLocator
from matplotlib.transforms import blended_transform_factory

from ..metrics import circle_errors
from .style import (
    LABEL_SIZE,
    LEGEND_SIZE,
    LETTERS,
    REF_COLOR,
    TICK_SIZE,
    TITLE_SIZE,
    _finite_max,
    _label,
    _new_figure,
    _no_data,
    _run_colors,
    _sequential_colors,
    _style,
)
from .traces import ErrorTrace, JointTrace, PathTrace, _run_maps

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
    runs = _run_maps(runs, JointTrace)
    if not runs:
        raise ValueError("joint_tracking_figure: no runs")
    ncol = len(runs)
    fig = _new_figure(4.6 * ncol + 0.6, 6.4, title)
    axes = fig.subplots(2, ncol, squeeze=False)
    colors = _run_colors([r["label"] for r in runs])
    qname = f"q{joint}" if isinstance(joint, (int, np.integer)) else str(joint)

    errors = []
    times = []
    for run in runs:
        tt = np.asarray(run.get("t", t), dtype=float).ravel()
        q_ref = np.asarray(run["q_ref"], dtype=float).ravel()
        q = np.asarray(run["q"], dtype=float).ravel()
        if not (tt.shape == q_ref.shape == q.shape):
            raise ValueError(f"run {run['label']!r}: t, q_ref and q must have the same length "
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
        label = str(run["label"])
        ax_q, ax_e = axes[0, j], axes[1, j]
        q_ref = np.asarray(run["q_ref"], dtype=float).ravel()
        q = np.asarray(run["q"], dtype=float).ravel()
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



_COMPONENTS = (("radial_mm", "radial", "outward > 0"), ("axial_mm", "axial", "along the circle's normal"),
               ("along_mm", "along the path", "ahead > 0, lag < 0"))


def _error_scale(values) -> tuple[float, str]:
    m = _finite_max(*[np.abs(v) for v in values])
    return (1e3, "µm") if not np.isfinite(m) or m < 1.0 else (1.0, "mm")


def _paths_figure(ref_xyz_mm, runs, title, magnify, colors, name_fmt) -> Figure:
    """The error along a circular path, per run: radial, axial and along-track against the path
    angle, the path itself at true scale as a small view, and the peaks in a table."""
    ref = np.asarray(ref_xyz_mm, dtype=float)
    if ref.ndim != 2 or ref.shape[1] != 3:
        raise ValueError(f"ref_xyz_mm must be (N, 3), got {ref.shape}")
    if isinstance(magnify, str) and magnify != "auto":
        raise ValueError(f"magnify must be 'auto' or a positive number, got {magnify!r}")
    if not isinstance(magnify, str) and not (float(magnify) > 0 and np.isfinite(float(magnify))):
        raise ValueError(f"magnify must be 'auto' or a positive number, got {magnify!r}")
    runs = _run_maps(runs, PathTrace)
    if not runs:
        raise ValueError("no runs")
    data = []
    for run in runs:
        r = np.asarray(run.get("ref_xyz_mm", ref), dtype=float)
        a = np.asarray(run["xyz_mm"], dtype=float)
        if a.shape != r.shape:
            raise ValueError(f"run {run['label']!r}: xyz_mm {a.shape} does not match its "
                             f"reference {r.shape} (give the run its own 'ref_xyz_mm')")
        data.append((str(run["label"]), r, a, circle_errors(r, a)))
    on_circle = all(d[3] is not None for d in data)

    fig = _new_figure(12.0, 8.2, title)
    fig.adrcarm_magnification = 1.0  # every path is drawn at true scale; the errors get their own axes
    gs = fig.add_gridspec(3, 2, width_ratios=[3.0, 1.25])
    axes = [fig.add_subplot(gs[0, 0])]
    axes += [fig.add_subplot(gs[i, 0], sharex=axes[0]) for i in (1, 2)]
    ax_path, ax_tab = fig.add_subplot(gs[0:2, 1]), fig.add_subplot(gs[2, 1])

    if on_circle:
        comps = [[d[3][key] for d in data] for key, _, _ in _COMPONENTS]
        xs = [d[3]["angle_deg"] for d in data]
        xlabel = "path angle φ from the start point [deg]"
        names = _COMPONENTS
    else:  # not a circle: the error's base-frame components against time, over the whole run
        comps = [[(a - r)[:, i] for (_l, r, a, _c) in data] for i in range(3)]
        xs = [np.arange(len(r), dtype=float) for (_l, r, _a, _c) in data]
        xlabel = "sample"
        names = (("x", "x", "base frame"), ("y", "y", "base frame"), ("z", "z", "base frame"))
    scale, unit = _error_scale([v for comp in comps for v in comp])
    width = 360.0 / ANGLE_BINS if on_circle else max(1.0, max(len(x) for x in xs) / ANGLE_BINS)
    alpha = 0.35 if len(data) == 1 else 0.16
    for i, (ax, comp, (_key, name, hint)) in enumerate(zip(axes, comps, names)):
        ax.axhline(0.0, color="#999999", lw=0.8)
        for (label, *_), x, e, c in zip(data, xs, comp, colors):
            centre, lo, hi, mean = _binned(x, e * scale, width)
            ax.fill_between(centre, lo, hi, color=c, alpha=alpha, lw=0, step="mid")
            ax.plot(centre, mean, color=c, lw=1.5, label=name_fmt(label))
        _style(ax)
        _label(ax, xlabel if i == 2 else None, f"{name} [{unit}]", f"({LETTERS[i]}) {name} error ({hint})")
        if i < 2:
            ax.tick_params(labelbottom=False)
        if not np.isfinite(_finite_max(*[np.abs(e) for e in comp])):
            _no_data(ax)
    if on_circle:
        axes[2].set_xlim(0, 360)
        axes[2].set_xticks(np.arange(0, 361, 45))
    handles, labels = axes[0].get_legend_handles_labels()
    per = f"{width:g}° of path" if on_circle else f"{width:g} samples"
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 5),
               fontsize=LEGEND_SIZE, frameon=False,
               title=f"line: mean error over each {per}; band: its range (min to max)",
               title_fontsize=LEGEND_SIZE)

    # the path at true scale, in the base-frame plane closest to the circle's
    n = data[0][3]["normal"] if on_circle else np.array([0.0, 0.0, 1.0])
    drop = int(np.argmax(np.abs(n)))
    i, j = [k for k in range(3) if k != drop]
    axn = "xyz"
    ax_path.plot(ref[:, i], ref[:, j], color=REF_COLOR, ls="--", lw=1.2, label="reference", zorder=3)
    for (label, _r, a, _c), c in zip(data, colors):
        ax_path.plot(a[:, i], a[:, j], color=c, lw=1.0, zorder=2)
    if on_circle:
        cd = data[0][3]
        mv = np.flatnonzero(cd["moving"])
        ahead = np.flatnonzero(cd["angle_deg"] >= 30.0)  # NaN compares False
        r0 = data[0][1]  # the run whose circle cd describes (it may have its own sampling)
        p0, p1 = r0[mv[0]], r0[ahead[0] if ahead.size else mv[-1]]
        ax_path.plot([p0[i]], [p0[j]], "o", color=REF_COLOR, ms=5, zorder=4)
        ax_path.annotate("φ = 0", (p0[i], p0[j]), xytext=(6, -12), textcoords="offset points",
                         fontsize=TICK_SIZE)
        ax_path.annotate("", xy=(p1[i], p1[j]), xytext=(p0[i], p0[j]),
                         arrowprops=dict(arrowstyle="->", color=REF_COLOR, lw=1.2))
        ax_path.plot([cd["centre_mm"][i]], [cd["centre_mm"][j]], "+", color="#777777", ms=8)
    ax_path.set_aspect("equal", adjustable="datalim")
    _style(ax_path)
    _label(ax_path, f"{axn[i]} [mm]", f"{axn[j]} [mm]",
           f"(d) {axn[i].upper()}O{axn[j].upper()} projection, true scale")
    ax_path.ticklabel_format(useOffset=False, style="plain")
    ax_path.tick_params(labelsize=TICK_SIZE - 1)

    # peaks
    ax_tab.axis("off")
    head = ["", *[nm[1].split()[0] for nm in names], "|e|"]
    rows = []
    for (label, r, a, _c), *vals in zip(data, *comps):
        e3 = np.linalg.norm(a - r, axis=1)
        rows.append([name_fmt(label)] + [_peak(v, scale) for v in vals] + [_peak(e3, scale)])
    table = ax_tab.table(cellText=rows, colLabels=head, loc="upper center", cellLoc="right",
                         colLoc="right", edges="horizontal")
    table.auto_set_font_size(False)
    table.set_fontsize(TICK_SIZE - 1)
    table.scale(1.0, 1.25)
    ax_tab.set_title(f"(e) max |error| [{unit}]", fontsize=TITLE_SIZE, loc="left")
    return fig


#: panels (a)-(c) summarise the error in this many bins of path angle (2 degrees each)
ANGLE_BINS = 180


def _binned(x, y, width):
    """Bin centres and the min, max and mean of the finite ``y`` in each bin of ``x``."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    if not ok.any():
        return np.array([np.nan]), np.array([np.nan]), np.array([np.nan]), np.array([np.nan])
    k = np.floor(x[ok] / width).astype(int)
    k -= k.min()
    nb = int(k.max()) + 1
    cnt = np.bincount(k, minlength=nb)
    mean = np.bincount(k, weights=y[ok], minlength=nb) / np.maximum(cnt, 1)
    lo = np.full(nb, np.inf)
    hi = np.full(nb, -np.inf)
    np.minimum.at(lo, k, y[ok])
    np.maximum.at(hi, k, y[ok])
    empty = cnt == 0
    for a in (mean, lo, hi):
        a[empty] = np.nan
    centre = (np.arange(nb) + np.floor(np.min(x[ok]) / width) + 0.5) * width
    return centre, lo, hi, mean


def _peak(v, scale) -> str:
    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    return f"{np.max(np.abs(v)) * scale:.3g}" if v.size else "–"


def cartesian_path_figure(ref_xyz_mm, runs: Sequence[Mapping], title: str,
                          magnify="auto") -> Figure:
    """Figs. 10-11: the end-point error along the circle, where it lives.

    ``ref_xyz_mm`` (N,3) mm; runs ``{"label": str, "xyz_mm": (N,3)}`` (a run may carry its own
    ``"ref_xyz_mm"``). Panels (a)-(c): the radial, axial and along-path error (see
    :func:`circle_errors`) against the path angle from the start point, in µm (mm when an error
    reaches 1 mm); (d) the paper's projection of the path in the base plane closest to the
    circle, at true scale, with the start point and the direction of travel; (e) the peaks. A
    reference that is not a circle gets the x, y, z error components against the sample index.
    ``magnify`` is accepted for compatibility and checked, but nothing is magnified:
    ``fig.adrcarm_magnification`` is 1.
    """
    runs = _run_maps(runs, PathTrace)
    colors = _run_colors([r["label"] for r in runs])
    return _paths_figure(ref_xyz_mm, runs, title, magnify, colors, lambda s: s)


def speeds_figure(ref_xyz_mm, runs: Sequence[Mapping], title: str, magnify="auto") -> Figure:
    """Fig. 12: one run per speed (labels like "w = 2 rad/s"), the same panels as
    :func:`cartesian_path_figure`, coloured along a sequential colour map in the given order
    (pass them slowest first). Runs with a different sample count need their own
    ``"ref_xyz_mm"``.
    """
    runs = _run_maps(runs, PathTrace)
    colors = _sequential_colors(len(runs))
    return _paths_figure(ref_xyz_mm, runs, title, magnify, colors, lambda s: s)


# --------------------------------------------------------------------------------------------
# Cartesian error vs time
# --------------------------------------------------------------------------------------------

_SECOND_COLORS = ("#222222", "#777777", "#aaaaaa")


def _split_label(label: str) -> tuple[str, str]:
    """"ADRC (paper)" -> ("ADRC", "paper"); a label without a trailing "(...)" is its own panel."""
    label = str(label)
    if label.endswith(")") and " (" in label:
        head, tail = label.rsplit(" (", 1)
        return head, tail[:-1]
    return label, ""


def cartesian_error_figure(t, runs: Sequence[Mapping], title: str, log_y=False) -> Figure:
    """Cartesian error norm vs time, one panel per controller, plus per-joint peak errors.

    ``t`` (N,) [s]; runs ``{"label": str, "error_mm": (N,) norm or (N,3) vector}`` (optionally
    their own ``"t"``, ``"panel"`` and ``"joint_max_error_rad": (n,)``). Runs share a panel when
    they have the same ``"panel"``, by default the label without a trailing "(...)": so "ADRC
    (paper)" and "ADRC (rigid)" are drawn together as "paper" and "rigid". Each panel has its own
    linear y axis in µm (mm once an error reaches 1 mm) from 0, so a 0.1 mm PI error does not
    flatten a 10 µm ADRC one; ``log_y=True`` makes them logarithmic (one decade per major tick)
    instead. If any run has ``joint_max_error_rad`` a last panel shows them as grouped bars in
    mrad with its legend below it.
    """
    runs = _run_maps(runs, ErrorTrace)
    if not runs:
        raise ValueError("cartesian_error_figure: no runs")
    series = []
    for run in runs:
        tt = np.asarray(run.get("t", t), dtype=float).ravel()
        e = np.asarray(run["error_mm"], dtype=float)
        if e.ndim == 2:
            e = np.linalg.norm(e, axis=1)
        e = e.ravel()
        if tt.shape != e.shape:
            raise ValueError(f"run {run['label']!r}: t {tt.shape} and error {e.shape} differ")
        panel, sub = _split_label(run["label"])
        series.append((str(run.get("panel", panel)), sub or str(run["label"]), tt, e))
    panels = list(dict.fromkeys(s[0] for s in series))
    pcolors = dict(zip(panels, _run_colors(panels)))
    has_bars = any(r.get("joint_max_error_rad") is not None for r in runs)

    ncol = min(len(panels), 2)
    nrow = math.ceil(len(panels) / ncol)
    fig = _new_figure(5.0 * ncol + (4.6 if has_bars else 0.0), 2.6 * nrow + 1.0, title)
    gs = fig.add_gridspec(nrow, ncol + (1 if has_bars else 0),
                          width_ratios=[1.0] * ncol + ([0.95] if has_bars else []))
    first = None
    styles = ("-", "--", ":", "-.")
    for p, name in enumerate(panels):
        ax = fig.add_subplot(gs[p // ncol, p % ncol], sharex=first)
        first = first or ax
        mine = [s for s in series if s[0] == name]
        scale, unit = _error_scale([e for *_, e in mine])
        for k, (_p, sub, tt, e) in enumerate(mine):
            fin = np.isfinite(e)
            peak = f"max {np.max(e[fin]) * scale:.3g} {unit}" if fin.any() else "no data"
            # the first run of a panel in its controller's colour, further ones dark and thin on top
            ax.plot(tt, e * scale, color=pcolors[name] if k == 0 else _SECOND_COLORS[(k - 1) % 3],
                    ls=styles[k % len(styles)] if k > 1 else "-", lw=1.1 if k == 0 else 0.8,
                    alpha=1.0 if k == 0 else 0.85, label=f"{sub}: {peak}", zorder=2 + k)
        if log_y:
            ax.set_yscale("log", nonpositive="mask")
        else:
            ax.set_ylim(bottom=0)
        _style(ax)
        bottom = p // ncol == nrow - 1 or p + ncol >= len(panels)
        _label(ax, "time [s]" if bottom else None, f"|p$_{{ref}}$ − p| [{unit}]",
               f"({LETTERS[p]}) {name}")
        ax.legend(fontsize=LEGEND_SIZE - 1, loc="upper right", framealpha=0.9)
        if not np.isfinite(_finite_max(*[e for *_, e in mine])):
            _no_data(ax)

    if has_bars:
        axb = fig.add_subplot(gs[:, ncol])
        bar_runs = [(run, s) for run, s in zip(runs, series) if run.get("joint_max_error_rad") is not None]
        n = max(len(np.asarray(r["joint_max_error_rad"]).ravel()) for r, _ in bar_runs)
        width = 0.8 / len(bar_runs)
        x = np.arange(n)
        subs = list(dict.fromkeys(s[1] for _, s in bar_runs))
        hatches = ("", "////", "..", "xx")
        for i, (run, (panel, sub, _t, _e)) in enumerate(bar_runs):
            v = np.full(n, np.nan)
            vals = np.asarray(run["joint_max_error_rad"], dtype=float).ravel() * 1e3
            v[: vals.size] = vals
            pos = x - 0.4 + width * (i + 0.5)
            h = hatches[subs.index(sub) % len(hatches)]
            axb.bar(pos, np.nan_to_num(v, nan=0.0), width * 0.92, color=pcolors[panel],
                    hatch=h, edgecolor="white" if h else None, lw=0, label=str(run["label"]))
            for q in pos[~np.isfinite(v)]:
                axb.text(q, 0, "×", ha="center", va="bottom", color=pcolors[panel], fontsize=LABEL_SIZE)
        axb.set_xticks(x, [f"J{i + 1}" for i in range(n)])
        _style(axb)
        axb.grid(False, axis="x")
        _label(axb, "joint", "max |joint error| [mrad]", f"({LETTERS[len(panels)]}) per-joint max error")
        axb.legend(fontsize=LEGEND_SIZE - 1, loc="upper center", bbox_to_anchor=(0.5, -0.12),
                   ncols=2, frameon=False)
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


