"""Small preallocated vector operations shared by the controllers (tick-cost critical).

Numpy calls on ``(n,)`` arrays cost about 0.3-0.5 us each; Python float scalars and ``np.clip``
cost several times more. These helpers keep every constant as an ``(n,)`` array and write into
preallocated outputs.
"""

from __future__ import annotations

import numpy as np

try:  # the clip ufunc itself (np.clip's Python wrapper costs ~3 us on (6,) arrays)
    from numpy._core.umath import clip as _uclip
except ImportError:  # pragma: no cover - numpy < 2
    try:
        from numpy.core.umath import clip as _uclip
    except ImportError:
        _uclip = None


def clip_into(x, lo, hi, out):
    """``out = min(max(x, lo), hi)`` elementwise (all arrays), one ufunc call when available."""
    if _uclip is not None:
        _uclip(x, lo, hi, out)
    else:
        np.minimum(x, hi, out=out)
        np.maximum(out, lo, out=out)
    return out


class FalGain:
    """``out = beta * fal(e, alpha, delta)`` (Eq. 16) into a preallocated array.

    Uses ``fal(e) = e max(|e|, delta)^(alpha-1)``; with ``alpha = 1`` on every joint it is
    ``beta e`` (one multiply).
    """

    def __init__(self, beta, alpha, delta, n: int):
        self.beta = np.broadcast_to(np.asarray(beta, float), (n,)).copy()
        self.alpha = np.broadcast_to(np.asarray(alpha, float), (n,)).copy()
        self.delta = np.broadcast_to(np.asarray(delta, float), (n,)).copy()
        self.linear = bool(np.all(self.alpha == 1.0))
        self._am1 = self.alpha - 1.0
        self._t = np.zeros(n)

    def slope(self) -> np.ndarray:
        """Largest slope (linear zone): ``beta delta^(alpha-1)``."""
        return self.beta * self.delta ** self._am1

    def __call__(self, e, out):
        if self.linear:
            np.multiply(self.beta, e, out)
            return out
        t = self._t
        np.absolute(e, t)
        np.maximum(t, self.delta, out=t)
        np.power(t, self._am1, t)
        np.multiply(t, e, t)
        np.multiply(self.beta, t, out)
        return out


class LimitFilter:
    """Amplitude limit ``|x| <= lim`` then an optional first-order low-pass (exact ZOH form).

    ``y <- y + c (clip(x) - y)`` with ``c = 1 - exp(-2 pi f h)``; ``f = 0`` means no filter. The
    output stays inside the limits (a convex combination of limited values), so nothing that is
    fed with it can wind up.
    """

    def __init__(self, lim, cutoff_hz, h: float, n: int):
        self.lim = np.broadcast_to(np.asarray(lim, float), (n,)).copy()
        self.nlim = -self.lim
        f = np.broadcast_to(np.asarray(cutoff_hz, float), (n,))
        self.c = np.where(f > 0, 1.0 - np.exp(-2.0 * np.pi * f * h), 1.0)
        self.filtered = bool(np.any(f > 0))
        self.y = np.zeros(n)
        self._t = np.zeros(n)
        self.track = False                    # accumulate "saturated" flags when True
        self.saturated = np.zeros(n, dtype=bool)
        self._b = np.zeros(n, dtype=bool)
        # the limited value before the filter: what saturation is judged on (a filter's lag is
        # not a saturation); without a filter it is the output itself
        self.clipped = np.zeros(n) if self.filtered else self.y

    def reset(self, y0) -> None:
        self.y[:] = np.minimum(np.maximum(y0, self.nlim), self.lim)

    def __call__(self, x):
        """Limit (and filter) ``x``; returns the internal output array ``y`` (a view).

        With ``track`` on, ``saturated |= (clip(x) != x)`` (cleared by the user)."""
        if self.filtered:
            t = self._t
            clip_into(x, self.nlim, self.lim, self.clipped)
            if self.track:
                np.not_equal(self.clipped, x, self._b)
                np.logical_or(self.saturated, self._b, self.saturated)
            np.subtract(self.clipped, self.y, t)
            np.multiply(t, self.c, t)
            np.add(self.y, t, self.y)
        else:
            clip_into(x, self.nlim, self.lim, self.y)
            if self.track:
                np.not_equal(self.y, x, self._b)
                np.logical_or(self.saturated, self._b, self.saturated)
        return self.y
