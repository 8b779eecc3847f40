"""ADRC primitives: fal (Eq. 16), fsg and fhan (Eq. 17), the tracking differentiator (Eq. 18).

All functions are vectorised over joints: arguments may be scalars or ``(n,)`` numpy arrays (and
broadcast against each other); no Python loop over joints.

Units are whatever the caller uses. In adrcarm the loops work on the motor side: positions in motor
rad, velocities in motor rad/s, ``r`` of the TD in motor rad/s^2.
"""

from __future__ import annotations

import numpy as np

from ._ops import clip_into

try:  # numba is a project dependency (the plant uses it); the numpy path stays as the fallback
    import numba as _numba
except ImportError:  # pragma: no cover
    _numba = None

__all__ = ["fal", "fsg", "fhan", "TrackingDifferentiator"]


def fal(e, alpha, delta):
    """Han's fal function, Eq. 16.

    ``fal(e, alpha, delta) = |e|^alpha sign(e)`` for ``|e| > delta`` and ``e / delta^(1-alpha)``
    for ``|e| <= delta``: a power law with a linear zone of slope ``delta^(alpha-1)`` around zero.

    Parameters
    ----------
    e : float or ndarray
        Error.
    alpha : float or ndarray
        Exponent, ``0 < alpha <= 1`` (``alpha = 1`` gives ``fal(e) = e``).
    delta : float or ndarray
        Half width of the linear zone, ``delta >= 0`` (``delta = 0``: pure power law).

    Returns
    -------
    ndarray or float
        Same broadcast shape as the arguments.

    Notes
    -----
    Computed as ``e * max(|e|, delta)^(alpha-1)``, which equals both branches of Eq. 16 and is
    continuous at ``|e| = delta``.
    """
    e = np.asarray(e, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    delta = np.asarray(delta, dtype=float)
    m = np.maximum(np.abs(e), delta)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(m > 0.0, e * m ** (alpha - 1.0), 0.0)
    return out[()] if out.ndim == 0 else out


def fsg(x, d):
    """``fsg(x, d) = [sign(x + d) - sign(x - d)] / 2`` (Eq. 17): 1 inside ``|x| < d``, 0 outside."""
    x = np.asarray(x, dtype=float)
    out = 0.5 * (np.sign(x + d) - np.sign(x - d))
    return out[()] if out.ndim == 0 else out


def fhan(x1, x2, r, h0):
    """Han's time-optimal synthesis function, Eq. 17.

    Parameters
    ----------
    x1 : float or ndarray
        Position error (TD state minus the signal, ``x1 - v``).
    x2 : float or ndarray
        Velocity.
    r : float or ndarray
        Speed factor, the largest acceleration the TD may use (> 0).
    h0 : float or ndarray
        Filter factor / step (> 0).

    Returns
    -------
    ndarray or float
        The acceleration ``fh`` of Eq. 18, ``|fh| <= r``.

    Notes
    -----
    Written exactly as Eq. 17 with ``fsg``. Since ``fsg(a, d)`` is 1 inside, 0 outside and 1/2 on
    the border, the last line equals ``-r clip(a/d, -1, 1)``, and the ``a`` line is continuous at
    ``|y| = d``; :class:`TrackingDifferentiator` uses these equivalent, cheaper forms.
    """
    x1 = np.asarray(x1, dtype=float)
    x2 = np.asarray(x2, dtype=float)
    d = r * h0 * h0
    a0 = h0 * x2
    y = x1 + a0
    a1 = np.sqrt(d * (d + 8.0 * np.abs(y)))
    a2 = a0 + np.sign(y) * (a1 - d) / 2.0
    fy = fsg(y, d)
    a = (a0 + y) * fy + a2 * (1.0 - fy)
    fa = fsg(a, d)
    out = -r * (a / d) * fa - r * np.sign(a) * (1.0 - fa)
    return out[()] if np.ndim(out) == 0 else out


def _td_step_py(X, v, r, h0, d):  # pragma: no cover - compiled below
    """One Eq. 17/18 step for every channel, in place on ``X = [x1; x2]`` (compiled kernel)."""
    n = X.shape[1]
    for j in range(n):
        x1 = X[0, j]
        x2 = X[1, j]
        dj = d[j]
        a0 = h0 * x2
        y = x1 - v[j] + a0
        ay = abs(y)
        if ay <= dj:
            a = a0 + y
        else:
            a1 = np.sqrt(dj * (dj + 8.0 * ay))
            a = a0 + np.copysign(0.5 * (a1 - dj), y)
        if abs(a) <= dj:
            fh = -r[j] * a / dj
        else:
            fh = -r[j] * np.copysign(1.0, a)
        X[0, j] = x1 + a0
        X[1, j] = x2 + h0 * fh


_td_step = _numba.njit(cache=True, nogil=True)(_td_step_py) if _numba is not None else None


class TrackingDifferentiator:
    """Tracking differentiator of Eq. 18 (vectorised over ``n`` channels).

    ``fh = fhan(x1 - v, x2, r, h0); x1 <- x1 + h0 x2; x2 <- x2 + h0 fh``, one call of
    :meth:`update` per sample of period ``h0``.

    Parameters
    ----------
    r : float or (n,) array
        Speed factor [signal units / s^2]: the largest acceleration of ``x1``.
    h0 : float
        Step = filter factor [s] (Eq. 18 uses the same ``h0`` for both).
    n : int
        Number of channels.

    Attributes
    ----------
    x1, x2 : (n,) ndarray
        Public state: the tracked signal and its derivative (views stay valid; updated in place).

    Notes
    -----
    Timing (checked in tests/control): after ``update(v_k)`` the state is ``x1 = x1_k + h0 x2_k``.
    For a step of height A from rest, ``x1`` arrives in about ``2 sqrt(A/r)`` without overshoot; a
    ramp of slope c is followed with ``x2 -> c`` and, when ``c >> r h0`` (time-optimal zone), a lag
    ``x1 - v -> -c^2/(2r)``. When ``c < r h0`` (linear zone of fhan) the TD is a dead-beat
    two-step filter and the lag after the update is one step, ``c h0``: ``x1`` is then the
    sample of the previous tick.
    """

    def __init__(self, r, h0: float, n: int):
        self.n = int(n)
        self.r = np.broadcast_to(np.asarray(r, dtype=float), (self.n,)).copy()
        self.h0 = float(h0)
        if np.any(self.r <= 0) or self.h0 <= 0:
            raise ValueError("TrackingDifferentiator needs r > 0 and h0 > 0")
        self.d = self.r * self.h0 * self.h0
        # precomputed constants of the cheap form of Eq. 17 (see update)
        self._h0 = np.full(self.n, self.h0)
        self._2d = 2.0 * self.d
        self._dd4 = 0.25 * self.d * self.d
        self._d2 = 0.5 * self.d
        self._k = -self.r * self.h0 / self.d      # h0 * (-r/d)
        self._lim = self.r * self.h0              # h0 * r
        self._nlim = -self._lim
        self._X = np.zeros((2, self.n))          # [x1; x2], updated with one add
        self._D = np.zeros((2, self.n))          # [h0 x2; h0 fh]
        self.x1 = self._X[0]
        self.x2 = self._X[1]
        self._y = np.zeros(self.n)
        self._a0 = self._D[0]
        self._t = np.zeros(self.n)
        self._u = self._D[1]

    def reset(self, x1, x2=0.0) -> None:
        """Set the state (e.g. ``x1`` = the first sample, ``x2 = 0``)."""
        self.x1[:] = x1
        self.x2[:] = x2

    use_compiled = _td_step is not None

    def update(self, v):
        """One step of Eq. 18 with the signal sample ``v`` (n,). Returns ``(x1, x2)`` (views).

        With numba available one compiled call does the step (about 1 us for six channels);
        otherwise the numpy form below (16 vector calls).

        Uses the equivalent forms of Eq. 17: ``(a1 - d)/2 = sqrt(d^2/4 + 2 d |y|) - d/2``, which
        is ``>= |y|`` exactly when ``|y| <= d`` (so ``min`` picks the branch of ``a``), and
        ``fh = -r clip(a/d, -1, 1)``; preallocated arrays, no allocation per call.
        """
        if self.use_compiled:
            _td_step(self._X, v, self.r, self.h0, self.d)
            return self.x1, self.x2
        y, a0, t, u = self._y, self._a0, self._t, self._u
        mul, add = np.multiply, np.add
        mul(self.x2, self._h0, a0)                # a0 = h0 x2
        np.subtract(self.x1, v, y)
        add(y, a0, y)                             # y = x1 - v + a0
        np.absolute(y, t)
        mul(t, self._2d, u)
        add(u, self._dd4, u)
        np.sqrt(u, u)
        np.subtract(u, self._d2, u)               # (a1 - d)/2
        np.minimum(t, u, out=u)
        np.copysign(u, y, u)                      # y inside |y| <= d, sign(y)(a1 - d)/2 outside
        add(u, a0, u)                             # a
        mul(u, self._k, u)                        # -h0 r a / d
        clip_into(u, self._nlim, self._lim, u)   # h0 fh = -h0 r clip(a/d, -1, 1)
        add(self._X, self._D, self._X)            # x1 <- x1 + h0 x2,  x2 <- x2 + h0 fh
        return self.x1, self.x2
