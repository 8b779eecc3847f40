"""ADRC primitives: fal (Eq. 16), fsg and fhan (Eq. 17), the tracking-differentiator step (Eq. 18).

Each equation is written once, compiled by numba. ``fal``, ``fsg`` and ``fhan`` are numba ufuncs:
called from Python they broadcast over scalars and arrays like any NumPy ufunc; called from
compiled code (the controllers' tasks) they are plain scalar functions. :func:`td_step` is the
compiled Eq. 18 update of every channel, in place; :class:`TrackingDifferentiator` only holds its
state for Python callers.

Units are whatever the caller uses. In adrcarm the loops work on the motor side: positions in motor
rad, velocities in motor rad/s, ``r`` of the TD in motor rad/s^2.
"""

from __future__ import annotations

import math

import numpy as np
from numba import vectorize

from .._infra.jit import njit

__all__ = ["fal", "fal_slope", "linear_zone_gain", "fsg", "fhan", "td_step", "TrackingDifferentiator",
           "FILTER_SECTIONS", "current_filter_coefficients", "biquad_step", "biquad_hold"]


@vectorize(["float64(float64, float64, float64)"], nopython=True)
def fal(e, alpha, delta):
    """Han's fal function, Eq. 16.

    ``fal(e, alpha, delta) = |e|^alpha sign(e)`` for ``|e| > delta`` and ``e / delta^(1-alpha)``
    for ``|e| <= delta``: a power law with a linear zone of slope ``delta^(alpha-1)`` around zero.
    ``0 < alpha <= 1`` (``alpha = 1`` gives ``fal(e) = e``), ``delta >= 0`` (``delta = 0``: pure
    power law).

    Computed as ``e * max(|e|, delta)^(alpha-1)``, which equals both branches of Eq. 16 and is
    continuous at ``|e| = delta`` (0 at ``e = delta = 0``). With ``alpha = 1`` the power is
    ``m^0 = 1`` for every ``m`` and the product ``e``: returned without calling ``pow`` (the
    linear gains of the ESOs and of the industrial cascade), the same number.
    """
    m = max(abs(e), delta)
    if m > 0.0:
        if alpha == 1.0:
            return e
        return e * m ** (alpha - 1.0)
    return 0.0


def fal_slope(alpha, delta):
    """The slope of fal's linear zone, ``delta^(alpha-1)`` (Eq. 16): the largest slope of
    ``fal(., alpha, delta)``, the gain of ``beta fal(e, alpha, delta)`` in a linearisation about
    ``e = 0`` being ``beta fal_slope(alpha, delta)``. 1 for ``alpha >= 1`` (``fal(e) = e``); a
    ``delta`` of 0 is taken as 1e-300 (a pure power law's slope at 0 is unbounded). NumPy, for
    the stability rules and the analysis models (arrays broadcast)."""
    a = np.asarray(alpha, dtype=float)
    d = np.asarray(delta, dtype=float)
    return np.where(a >= 1.0, 1.0, np.power(np.maximum(d, 1e-300), a - 1.0))


def linear_zone_gain(beta, alpha, delta):
    """``beta delta^(alpha-1)``: the gain of the term ``beta fal(e, alpha, delta)`` (Eq. 16) in
    fal's linear zone ``|e| <= delta``, where it is largest (``beta`` times :func:`fal_slope`).
    A gain ``beta`` with ``alpha = 1`` is linear and its gain is ``beta``. The slope every
    stability rule, linear model and diagnosis uses; NumPy, per-joint arrays broadcast."""
    return np.asarray(beta, dtype=float) * fal_slope(alpha, delta)


@njit(refcount=False)
def _sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(refcount=False)
def _fsg(x, d):
    """``fsg(x, d) = [sign(x + d) - sign(x - d)] / 2`` (Eq. 17): 1 inside ``|x| < d``, 0 outside,
    1/2 on the border."""
    return 0.5 * (_sign(x + d) - _sign(x - d))


fsg = vectorize(["float64(float64, float64)"], nopython=True)(_fsg)
fsg.__doc__ = _fsg.__doc__


@vectorize(["float64(float64, float64, float64, float64)"], nopython=True)
def fhan(x1, x2, r, h0):
    """Han's time-optimal synthesis function, Eq. 17.

    ``x1`` position error (TD state minus the signal, ``x1 - v``), ``x2`` velocity, ``r`` speed
    factor (the largest acceleration, > 0), ``h0`` filter factor (> 0). Returns the acceleration
    ``fh`` of Eq. 18, ``|fh| <= r``. Eq. 17::

        d = r h0^2,  a0 = h0 x2,  y = x1 + a0,  a1 = sqrt(d (d + 8 |y|))
        a2 = a0 + sign(y) (a1 - d) / 2
        a = (a0 + y) fsg(y, d) + a2 (1 - fsg(y, d))
        fhan = -r (a / d) fsg(a, d) - r sign(a) (1 - fsg(a, d))

    Each line is evaluated with :func:`fsg` as written, except that the branch ``fsg`` switches
    off is not computed (``a2`` needs a square root): with ``fsg = 1`` the line is its first
    term, with ``fsg = 0`` its second, and on the border (``fsg = 1/2``, where both agree) the
    mean of the two.
    """
    d = r * h0 * h0
    a0 = h0 * x2
    y = x1 + a0
    sy = _fsg(y, d)
    a = a0 + y
    if sy != 1.0:
        a1 = math.sqrt(d * (d + 8.0 * abs(y)))
        a2 = a0 + math.copysign(0.5 * (a1 - d), y)
        a = a2 if sy == 0.0 else a * sy + a2 * (1.0 - sy)
    sa = _fsg(a, d)
    if sa == 1.0:
        return -r * a / d
    if sa == 0.0:
        return -r * math.copysign(1.0, a)
    return (-r * a / d) * sa - r * math.copysign(1.0, a) * (1.0 - sa)


@njit(refcount=False)
def td_step(x1, x2, v, r, h0):
    """One step of the tracking differentiator, Eq. 18, for every channel, in place.

    ``fh = fhan(x1 - v, x2, r, h0);  x1 <- x1 + h0 x2;  x2 <- x2 + h0 fh``.
    ``x1, x2, v, r`` are ``(n,)`` arrays, ``h0`` the step [s] (Eq. 18 uses the same ``h0`` as
    step and filter factor).
    """
    for j in range(x1.size):
        fh = fhan(x1[j] - v[j], x2[j], r[j], h0)
        x1[j] = x1[j] + h0 * x2[j]
        x2[j] = x2[j] + h0 * fh


class TrackingDifferentiator:
    """The state of a tracking differentiator of Eq. 18 over ``n`` channels (for Python callers).

    Parameters
    ----------
    r : float or (n,) array
        Speed factor [signal units / s^2]: the largest acceleration of ``x1``.
    h0 : float
        Step = filter factor [s].
    n : int
        Number of channels.

    Attributes
    ----------
    x1, x2 : (n,) ndarray
        The tracked signal and its derivative (updated in place by :func:`td_step`).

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
        self.x1 = np.zeros(self.n)
        self.x2 = np.zeros(self.n)

    def reset(self, x1, x2=0.0) -> None:
        """Set the state (e.g. ``x1`` = the first sample, ``x2 = 0``)."""
        self.x1[:] = x1
        self.x2[:] = x2

    def update(self, v):
        """One step of Eq. 18 with the signal sample ``v`` (n,). Returns ``(x1, x2)``."""
        v = np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=float), (self.n,)))
        td_step(self.x1, self.x2, v, self.r, self.h0)
        return self.x1, self.x2


# ---------------------------------------------------------------------------- current filters
#: the sections of the current-command filter of every joint: a low-pass and two notches
FILTER_SECTIONS = 3


def current_filter_coefficients(h: float, lowpass_hz, notch_hz=(), notch_depth=(), notch_width=(),
                                n: int | None = None) -> np.ndarray:
    """The coefficients of the current-command filter of every joint, ``(n, 3, 5)``: per joint
    three biquad sections ``[b0, b1, b2, a1, a2]`` of ``H(z) = (b0 + b1 z^-1 + b2 z^-2) /
    (1 + a1 z^-1 + a2 z^-2)`` in series, sampled at ``h`` [s]: a low-pass, then up to two notches.
    A section that is off (a frequency of 0) is ``[1, 0, 0, 0, 0]``, the identity.

    * **low-pass** (``lowpass_hz`` = ``f_c`` [Hz]): second-order Butterworth,
      ``w_c^2 / (s^2 + sqrt(2) w_c s + w_c^2)``;
    * **notch** ``i`` (``notch_hz[i]`` = ``f_0`` [Hz], ``notch_depth[i]`` = ``d``, the linear gain
      at the centre, ``0 < d <= 1``; ``notch_width[i]`` = ``B`` [Hz], the bandwidth, ``B = 2
      zeta f_0``, the -3 dB width of the full notch ``d = 0``):
      ``(s^2 + 2 d zeta w_0 s + w_0^2) / (s^2 + 2 zeta w_0 s + w_0^2)``.

    Each is discretised by the bilinear transform with the frequency prewarped at its own
    ``f_c`` or ``f_0`` (``scipy.signal.bilinear`` of the prewarped prototype), so the digital
    filter's gain at that frequency is the continuous one's: ``1/sqrt(2)`` at ``f_c``, exactly
    ``d`` at ``f_0``; every section has a DC gain of 1. Frequencies must lie in ``(0, 1 / (2 h))``
    (the caller validates, :func:`adrcarm.control.rules.check_rules`).
    """
    from scipy.signal import bilinear

    fs = 1.0 / float(h)
    lp = np.atleast_1d(np.asarray(lowpass_hz, float))
    if n is None:
        n = lp.size
    lp = np.broadcast_to(lp, (n,))
    out = np.zeros((n, FILTER_SECTIONS, 5))
    out[:, :, 0] = 1.0

    def warp(f):       # the analogue frequency that the bilinear transform maps onto f [rad/s]
        return 2.0 * fs * np.tan(np.pi * f / fs)

    def put(j, sec, b, a):
        bz, az = bilinear(b, a, fs)
        out[j, sec] = [bz[0] / az[0], bz[1] / az[0], bz[2] / az[0], az[1] / az[0], az[2] / az[0]]

    for j in range(n):
        if lp[j] > 0:
            w = warp(lp[j])
            put(j, 0, [w * w], [1.0, np.sqrt(2.0) * w, w * w])
    for i, (f0, d, bw) in enumerate(zip(notch_hz, notch_depth, notch_width)):
        f0, d, bw = (np.broadcast_to(np.asarray(x, float), (n,)) for x in (f0, d, bw))
        for j in range(n):
            if f0[j] > 0:
                w = warp(f0[j])
                z = 0.5 * bw[j] / f0[j]            # B = 2 zeta f_0
                put(j, 1 + i, [1.0, 2.0 * d[j] * z * w, w * w], [1.0, 2.0 * z * w, w * w])
    return out


@njit(refcount=False)
def biquad_step(x, coef, z):
    """One sample of every joint's biquad cascade, in place: ``x[j] <- H_j(x[j])``.

    ``coef`` ``(n, S, 5)`` from :func:`current_filter_coefficients`, ``z`` ``(n, S, 2)`` the
    sections' states, direct form II transposed: ``y = b0 x + z1``, ``z1 <- b1 x - a1 y + z2``,
    ``z2 <- b2 x - a2 y``.
    """
    for j in range(x.shape[0]):
        v = x[j]
        for s in range(coef.shape[1]):
            y = coef[j, s, 0] * v + z[j, s, 0]
            z[j, s, 0] = coef[j, s, 1] * v - coef[j, s, 3] * y + z[j, s, 1]
            z[j, s, 1] = coef[j, s, 2] * v - coef[j, s, 4] * y
            v = y
        x[j] = v


@njit(refcount=False)
def biquad_hold(x, coef, z):
    """Set every joint's cascade at rest at the constant input ``x[j]`` (its output ``x[j]``: each
    section has a DC gain of 1): ``z2 = (b2 - a2) x``, ``z1 = (b1 - a1) x + z2``."""
    for j in range(x.shape[0]):
        for s in range(coef.shape[1]):
            z[j, s, 1] = (coef[j, s, 2] - coef[j, s, 4]) * x[j]
            z[j, s, 0] = (coef[j, s, 1] - coef[j, s, 3]) * x[j] + z[j, s, 1]
