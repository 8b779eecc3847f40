"""Colours, sizes and axes styling shared by every figure, and :func:`save_figure` (byte-stable PNG + SVG)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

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

#: What makes saved figures byte-stable run to run: a fixed seed for the ids matplotlib puts in an
#: SVG (``svg.hashsalt``; otherwise random per run) and no creation date in the metadata.
_STABLE_RC = {"svg.hashsalt": "adrcarm", "svg.fonttype": "path"}
_SAVE = (("png", {"dpi": 150, "metadata": {"Software": None}}),
         ("svg", {"metadata": {"Date": None, "Creator": None}}))


def save_figure(fig: Figure, path_stem: str | os.PathLike) -> list[Path]:
    """Write ``<path_stem>.png`` (150 dpi) and ``<path_stem>.svg``; return both paths.

    Each file is written to a temporary name in the target directory and then moved into place
    with ``os.replace`` (so a reader never sees a half-written file), with the user's umask. The
    directory is created. A trailing ``.png``/``.svg`` on ``path_stem`` is ignored. Nothing is
    closed, but the figure's layout is fixed at the first save (constrained layout would move the
    axes a little at each draw). The bytes depend on the figure alone: the same figure saved twice,
    in one process or two, gives identical files (no date, no matplotlib version, fixed SVG ids).
    """
    from matplotlib import rc_context

    from .._infra.files import atomic_write

    stem = Path(path_stem)
    if stem.suffix.lower() in (".png", ".svg"):
        stem = stem.with_suffix("")
    stem.parent.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    with rc_context(_STABLE_RC):
        if fig.get_layout_engine() is not None and not getattr(fig, "_adrcarm_layout_fixed", False):
            # constrained layout moves the axes a little at every draw: lay out once, then keep
            # those positions so the PNG, the SVG and any later save show the same layout
            fig.draw_without_rendering()
            fig.set_layout_engine("none")
            fig._adrcarm_layout_fixed = True
        for fmt, kwargs in _SAVE:
            final = Path(f"{stem}.{fmt}")
            with atomic_write(final, "wb") as fh:
                fig.savefig(fh, format=fmt, facecolor="white", **kwargs)
            written.append(final)
    return written

