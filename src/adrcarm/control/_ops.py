"""Amplitude limits and first-order low-pass filters of the controllers' outputs, compiled.

Not equations of the paper but the limits every drive has: ``|u1| <= 1.5 eta qd_max`` on the
velocity command and ``|u| <= i_peak`` on the current (docs/controllers.md), each optionally
followed by a first-order low-pass filter in its exact zero-order-hold form.
"""

from __future__ import annotations

import numpy as np

from .._infra.jit import njit

__all__ = ["limit", "low_pass_gain", "limit_filter", "limit_into"]


@njit(refcount=False)
def limit(x, lim):
    """``sat(x) = min(max(x, -lim), lim)``, the symmetric amplitude limit."""
    return min(max(x, -lim), lim)


def low_pass_gain(cutoff_hz, h: float) -> np.ndarray:
    """``c = 1 - exp(-2 pi f h)`` of the exact ZOH first-order low-pass ``y <- y + c (x - y)``
    at cut-off ``f`` [Hz] sampled every ``h`` [s]; ``f = 0`` (no filter) gives ``c = 1``."""
    f = np.asarray(cutoff_hz, dtype=float)
    return np.where(f > 0, 1.0 - np.exp(-2.0 * np.pi * f * h), 1.0)


@njit(refcount=False)
def limit_into(x, lim, out):
    """``out = sat(x)`` elementwise (``out`` may be ``x``)."""
    for j in range(x.size):
        out[j] = limit(x[j], lim[j])


@njit(refcount=False)
def limit_filter(x, lim, c, filtered, y, clipped, track, saturated):
    """Limit ``x`` to ``|x| <= lim`` then low-pass it into ``y``, in place.

    ``clipped = sat(x)``; ``y <- y + c (clipped - y)`` when ``filtered`` (else ``y = clipped``).
    The output stays inside the limits (a convex combination of limited values), so nothing fed
    with it can wind up. With ``track``: ``saturated |= (clipped != x)`` -- saturation is judged
    before the filter (a filter's lag is not a saturation). ``clipped`` may be ``y`` when the
    filter is off.
    """
    for j in range(x.size):
        s = limit(x[j], lim[j])
        if track and s != x[j]:
            saturated[j] = True
        if filtered:
            clipped[j] = s
            y[j] = y[j] + c[j] * (s - y[j])
        else:
            y[j] = s
            clipped[j] = s
