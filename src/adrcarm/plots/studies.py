"""Figures of a study: distribution (ECDF, box plot), each factor against the error, sensitivity indices."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from .style import LEGEND_SIZE, LETTERS, _label, _new_figure, _no_data, _run_colors, _style
from .traces import FactorValues, SensitivityIndices, _run_maps

# --------------------------------------------------------------------------------------------
# Study figures
# --------------------------------------------------------------------------------------------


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


def study_factors_figure(factors: Sequence[FactorValues], y: Mapping[str, Sequence[float]], ylabel: str,
                         title: str) -> Figure:
    """One scatter panel per factor: the metric of every finished run against the factor's value.

    ``factors``: :class:`FactorValues` (categorical factors are drawn at their category's
    position, spread a little); ``y``: controller label -> the metric, in the same order as each
    factor's ``x``.
    """
    factors = _run_maps(factors, FactorValues)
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


def study_sensitivity_figure(indices: Sequence[SensitivityIndices], method: str, title: str) -> Figure:
    """Global sensitivity indices per factor, grouped by controller, with confidence intervals.

    ``indices``: one :class:`SensitivityIndices` per controller, all over the same factors; the
    second panel shows ``ST`` (``method="sobol"``) or ``delta`` (``method="delta"``).
    """
    indices = {r["label"]: r for r in _run_maps(indices, SensitivityIndices)}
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


def history_region_figure(region: Mapping, title: str) -> Figure:
    """The non-implausible region of a history match: every pair of unknowns (lower triangle), each
    plant a point coloured by its class (ruled out by the linear checks, ruled out by a simulated
    observation, non-implausible in wave k), the non-implausible plants drawn on top.

    ``region``: ``{"factors": {name: values}, "classes": [class per plant]}``.
    """
    names = list(region["factors"])
    cls = np.asarray(region["classes"], dtype=object)
    if not names:
        raise ValueError("history_region_figure: no numeric factor")
    X = np.array([np.asarray(region["factors"][k], dtype=float) for k in names]).T
    d = len(names)
    panels = max(1, d - 1)
    fig = _new_figure(2.6 * panels + 0.8, 2.6 * panels + 1.0, title)
    axes = np.atleast_2d(fig.subplots(panels, panels, squeeze=False))
    order = sorted(set(cls), key=lambda c: (c.startswith("non-implausible"), c))
    style = {"ruled out by the linear checks": ("#c8c8c8", 2.0), "ruled out by a simulated observation": ("#808080", 3.0)}
    good = [c for c in order if c not in style]
    palette = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"]
    for k, c in enumerate(good):
        style[c] = (palette[k % len(palette)], 5.0)
    for i in range(panels):
        for j in range(panels):
            ax = axes[i, j]
            if j > i:
                ax.set_visible(False)
                continue
            xi, yi = j, i + 1
            for c in order:
                m = cls == c
                if not m.any():
                    continue
                col, ms = style[c]
                ax.plot(X[m, xi], X[m, yi], ".", ms=ms, color=col, alpha=0.8 if c in good else 0.5,
                        label=f"{c} ({int(m.sum())})" if (i, j) == (0, 0) else None, rasterized=int(m.sum()) > 500)
            _style(ax)
            _label(ax, names[xi] if i == panels - 1 else None, names[yi] if j == 0 else None)
            if d == 1:
                ax.set_ylabel("")
    if d == 1:
        axes[0, 0].cla()
        for c in order:
            m = cls == c
            axes[0, 0].plot(X[m, 0], np.zeros(int(m.sum())), ".", color=style[c][0], label=f"{c} ({int(m.sum())})")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncols=2, fontsize=LEGEND_SIZE,
               markerscale=2)
    return fig
