"""Frequency-domain figures of the joint loops: open-loop Bode plots with margins, closed loops."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from .style import _OTHER_COLORS, LEGEND_SIZE, REF_COLOR, TICK_SIZE, _label, _new_figure, _run_colors, _style

# --------------------------------------------------------------------------------------------
# Frequency-domain figures
# --------------------------------------------------------------------------------------------

def _db(x) -> np.ndarray:
    return 20.0 * np.log10(np.maximum(np.abs(np.asarray(x, complex)), 1e-300))


def _phase_deg(x) -> np.ndarray:
    """Unwrapped phase in degrees, shifted so that it starts within (-360, 0]."""
    ph = np.degrees(np.unwrap(np.angle(np.asarray(x, complex))))
    if ph.size:
        ph = ph - 360.0 * np.ceil(ph[0] / 360.0)
    return ph


def loop_bode_figure(omega, curves: Sequence[Mapping], title: str, measured: Sequence[Mapping] = ()) -> Figure:
    """Bode magnitude and phase of open loops, margins marked.

    ``curves``: dicts with ``label``, ``L`` (complex, on ``omega`` [rad/s]) and optionally
    ``margins`` (``gain_margin_db``, ``phase_margin_deg``, ``crossover_rad_s``,
    ``phase_crossover_rad_s``): the gain crossover is marked with the phase margin (a vertical bar
    from -180 degrees to the phase), the phase crossover with the gain margin (a bar from 0 dB down
    to the magnitude). ``measured``: dicts with ``label``, ``omega``, ``L`` drawn as open circles
    over the models, the i-th in the colour of the i-th curve.
    """
    fig = _new_figure(8.0, 6.4, title)
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    colors = _run_colors([c["label"] for c in curves])
    w = np.asarray(omega, float)
    for k, (c, col) in enumerate(zip(curves, colors)):
        mag, ph = _db(c["L"]), _phase_deg(c["L"])
        ax_m.semilogx(w, mag, color=col, lw=1.5, label=c["label"])
        ax_p.semilogx(w, ph, color=col, lw=1.5, label=c["label"])
        m = c.get("margins") or {}
        wgc, pm = m.get("crossover_rad_s"), m.get("phase_margin_deg")
        if wgc and pm is not None and np.isfinite(wgc):
            ph_c = np.interp(np.log(wgc), np.log(w), ph)
            base = ph_c - pm
            ax_p.plot([wgc, wgc], [base, ph_c], color=col, lw=2.5, alpha=0.6)
            ax_p.annotate(f"PM {pm:.0f}°", (wgc, ph_c), xytext=(4, 4 + 12 * k), textcoords="offset points",
                          fontsize=TICK_SIZE, color=col)
            ax_m.axvline(wgc, color=col, lw=0.7, ls=":")
        wpc, gm = m.get("phase_crossover_rad_s"), m.get("gain_margin_db")
        if wpc and gm is not None and np.isfinite(wpc) and np.isfinite(gm):
            ax_m.plot([wpc, wpc], [0.0, -gm], color=col, lw=2.5, alpha=0.6)
            ax_m.annotate(f"GM {gm:.1f} dB", (wpc, -gm), xytext=(4, -12 - 12 * k), textcoords="offset points",
                          fontsize=TICK_SIZE, color=col)
    for i, mdat in enumerate(measured):
        col = colors[i] if i < len(colors) else _OTHER_COLORS[i % len(_OTHER_COLORS)]
        ax_m.semilogx(mdat["omega"], _db(mdat["L"]), "o", ms=5, mfc="none", color=col, label=mdat["label"])
        ph_meas = np.degrees(np.angle(np.asarray(mdat["L"], complex)))
        # place each measured phase on the model's branch nearest to it
        if curves:
            ref_ph = np.interp(np.log(mdat["omega"]), np.log(w), _phase_deg(curves[min(i, len(curves) - 1)]["L"]))
            ph_meas = ph_meas + 360.0 * np.round((ref_ph - ph_meas) / 360.0)
        ax_p.semilogx(mdat["omega"], ph_meas, "o", ms=5, mfc="none", color=col, label=mdat["label"])
    ax_m.axhline(0.0, color=REF_COLOR, lw=0.8)
    lo, hi = ax_p.get_ylim()
    for m180 in range(int(np.floor((lo - 180) / 360)), int(np.ceil((hi - 180) / 360)) + 1):
        y180 = 180.0 + 360.0 * m180      # every -180 deg branch the phase visits
        if lo <= y180 <= hi:
            ax_p.axhline(y180, color=REF_COLOR, lw=0.8, ls="--")
    for ax in (ax_m, ax_p):
        _style(ax)
    _label(ax_m, None, "|L| [dB]", "(a) magnitude")
    _label(ax_p, "frequency [rad/s]", "phase [deg]", "(b) phase")
    ax_m.legend(fontsize=LEGEND_SIZE, loc="upper right")
    return fig


def closed_loop_figure(omega, curves: Sequence[Mapping], title: str) -> Figure:
    """|S|, |T|, load torque to link position error and encoder noise to current, on one page.

    ``curves``: dicts with ``label`` and complex ``S``, ``T``, ``load`` [rad/(N m)], ``noise``
    [A/motor rad] on ``omega`` [rad/s]. The peak of |S| is marked.
    """
    fig = _new_figure(10.0, 7.0, title)
    axs = fig.subplots(2, 2, sharex=True).ravel()
    colors = _run_colors([c["label"] for c in curves])
    w = np.asarray(omega, float)
    spec = [("S", "|S| [dB]", "(a) sensitivity S"), ("T", "|T| [dB]", "(b) complementary sensitivity T"),
            ("load", "|q / tau| [dB rad/(N m)]", "(c) load torque to link position error"),
            ("noise", "|u / n| [dB A/rad]", "(d) encoder noise to current")]
    for ax, (key, ylab, ttl) in zip(axs, spec):
        for k, (c, col) in enumerate(zip(curves, colors)):
            mag = _db(c[key])
            ax.semilogx(w, mag, color=col, lw=1.5, label=c["label"])
            if key == "S":
                i = int(np.argmax(mag))
                ax.plot(w[i], mag[i], "v", color=col, ms=7)
                ax.annotate(f"peak {mag[i]:.1f} dB", (w[i], mag[i]), xytext=(-70, -16 - 12 * k),
                            textcoords="offset points", fontsize=TICK_SIZE, color=col)
        if key in ("S", "T"):
            ax.axhline(0.0, color=REF_COLOR, lw=0.8)
        _style(ax)
        _label(ax, "frequency [rad/s]" if key in ("load", "noise") else None, ylab, ttl)
    axs[0].legend(fontsize=LEGEND_SIZE, loc="lower right")
    return fig




