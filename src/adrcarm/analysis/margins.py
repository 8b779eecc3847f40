"""Stability margins, bandwidths and peak sensitivity of a loop, with python-control.

``phase_margin_deg`` is the smallest of python-control's ``stability_margins`` over all gain
crossovers; ``gain_margin_db`` the smallest upward one (see :func:`_upper_gain_margin`); ``delay_margin_s = phase margin [rad] / gain crossover [rad/s]``
(the extra pure delay the loop tolerates); ``crossover_rad_s`` is the gain crossover, which we
call the loop's bandwidth; ``peak_sensitivity_db = max |1/(1+L)|`` on the frequency grid.
Margins read off a Bode plot only mean stability when the open loop is stable; the closed-loop
spectral radius is reported beside them and is the test that decides.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import control as ct
import numpy as np

__all__ = ["Margins", "margins_of", "frequency_grid"]


@dataclass(frozen=True)
class Margins:
    gain_margin_db: float
    phase_margin_deg: float
    delay_margin_s: float
    crossover_rad_s: float
    phase_crossover_rad_s: float
    peak_sensitivity_db: float

    def as_dict(self) -> dict:
        return {k: (None if not math.isfinite(v) else float(v)) for k, v in asdict(self).items()}

    def meets(self, pm_deg: float, gm_db: float, s_db: float | None = None) -> bool:
        ok = self.phase_margin_deg >= pm_deg and self.gain_margin_db >= gm_db
        return ok and (s_db is None or self.peak_sensitivity_db <= s_db)


def frequency_grid(h: float, n: int = 600, w_min: float = 1.0) -> np.ndarray:
    """Log grid from ``w_min`` to just below the Nyquist frequency ``pi / h`` [rad/s]."""
    return np.logspace(np.log10(w_min), np.log10(np.pi / h * 0.999), n)


def _f(x) -> float:
    return float("nan") if x is None else float(x)


def _upper_gain_margin(gms, wpcs):
    """The gain margin a drive tuner reads: the smallest factor > 1 by which the gain may rise at a
    phase crossover. Crossings where |L| > 1 (a loop with integrators crosses -180 degrees at low
    frequency) only limit how far the gain may *fall*; they count only when no crossing gives an
    upper margin."""
    gms, wpcs = np.asarray(gms, float), np.asarray(wpcs, float)
    if gms.size == 0:
        return math.inf, math.nan
    up = gms >= 1.0
    pick = np.flatnonzero(up) if up.any() else np.arange(gms.size)
    i = pick[np.argmin(gms[pick])] if up.any() else pick[np.argmax(gms[pick])]
    return float(gms[i]), float(wpcs[i])


def margins_of(L, omega=None, nyquist=None) -> Margins:
    """Margins of the open loop ``L``: a discrete ``StateSpace`` (margins by python-control, peak
    |S| on ``omega``) or a complex response sampled on ``omega`` (an FRD for python-control).

    A sampled loop can cross -180 degrees exactly at the Nyquist frequency (``z = -1``: a P loop
    on a sampled integrator does), where python-control looks for no crossing; ``L(-1)`` (or
    ``nyquist = (omega_nyquist, response there)`` for sampled data) is checked as well.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if isinstance(L, ct.LTI):
            if omega is None:
                omega = frequency_grid(L.dt)
            resp = ct.frequency_response(L, omega).complex.ravel()
            # margins on the sampled response: the polynomial route loses accuracy on the
            # 10-20-state loops here (a lightly damped gear mode, poles near z = 1)
            sys = ct.frd(resp, omega)
            nyquist = (math.pi / L.dt, complex(np.squeeze(L(-1.0)))) if L.dt else None
        else:
            resp = np.asarray(L, complex)
            sys = ct.frd(resp, omega)
        gms, pms, _sm, wpcs, wgcs, _wms = ct.stability_margins(sys, returnall=True)
    gm, wpc = _upper_gain_margin(np.atleast_1d(gms), np.atleast_1d(wpcs))
    pms, wgcs = np.atleast_1d(pms), np.atleast_1d(wgcs)
    if pms.size:
        i = int(np.argmin(pms))
        pm, wgc = float(pms[i]), float(wgcs[i])
    else:
        pm, wgc = math.inf, math.nan
    if nyquist is not None:
        w_ny, v = nyquist[0], complex(nyquist[1])
        if abs(v.imag) <= 1e-6 * max(1e-12, abs(v)) and v.real < 0:
            g_ny = 1.0 / abs(v.real)
            if not (math.isfinite(gm) and gm <= g_ny):
                gm, wpc = g_ny, float(w_ny)
    gm_db = 20 * math.log10(gm) if gm > 0 and math.isfinite(gm) else (math.inf if not math.isfinite(gm) else -math.inf)
    dm = math.radians(pm) / wgc if math.isfinite(pm) and math.isfinite(wgc) and wgc > 0 else math.inf
    ps = float(20 * np.log10(np.max(np.abs(1.0 / (1.0 + resp)))))
    return Margins(gm_db, pm, dm, wgc, wpc, ps)
