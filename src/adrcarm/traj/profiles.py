"""Rest-to-rest speed profiles of a path parameter ``s(t)``.

The profile used throughout adrcarm is a *smoothstep-blended* trapezoid: the speed rises from 0 to
the peak speed ``v`` during a ramp of duration ``Ta`` along a smoothstep polynomial of the
normalised time ``u = t / Ta``, cruises at ``v``, and falls back to zero along the mirrored
polynomial. Two shapes are offered:

``"quintic"`` (default)
    ``sdot = v (10 u^3 - 15 u^4 + 6 u^5)``: acceleration ``30 v/Ta u^2 (1-u)^2`` and jerk are
    continuous everywhere (jerk is zero at the ends of each ramp); the snap (4th derivative) jumps.
    Peak acceleration ``1.875 v/Ta``, peak |jerk| ``5.7735 v/Ta^2``.
``"cubic"``
    ``sdot = v (3 u^2 - 2 u^3)``: continuous acceleration, bounded jerk that jumps at the ramp ends.
    Peak acceleration ``1.5 v/Ta``, peak |jerk| ``6 v/Ta^2``.

Both ramps cover exactly ``v Ta / 2`` of path. ``s``, ``sdot``, ``sddot`` and ``sdddot`` are
evaluated from the closed-form polynomials (never differentiated numerically).

If the length is too short to reach the requested cruise speed the peak speed is lowered (the
profile then has no cruise phase); this is not an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

# Per shape: coefficients of sdot/v as a polynomial in u (ascending powers), the peak of
# (acceleration * Ta / v) and of (|jerk| * Ta^2 / v).
_SHAPES = {
    "quintic": (np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0]), 1.875, 10.0 / math.sqrt(3.0)),
    "cubic": (np.array([0.0, 0.0, 3.0, -2.0]), 1.5, 6.0),
}


def _positive(name: str, value, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(None, name, value, "a positive finite number") from None
    if not math.isfinite(x) or x <= 0.0:
        raise ConfigError(None, name, value, "a positive finite number")
    return x


@dataclass(frozen=True)
class SpeedProfile:
    """A rest-to-rest profile of a path parameter ``s`` (m, or any unit of length).

    Build it with :meth:`SpeedProfile.plan` rather than directly.

    Attributes
    ----------
    length : float
        Total path length covered, ``s(T) = length`` [m].
    v_peak : float
        Speed actually reached [m/s] (the requested cruise speed, or less if the length is short).
    ramp_time : float
        Duration ``Ta`` of each of the acceleration and deceleration ramps [s].
    cruise_time : float
        Duration of the constant-speed phase [s] (0 when the peak speed was lowered).
    shape : str
        ``"quintic"`` or ``"cubic"`` (see the module docstring).
    """

    length: float
    v_peak: float
    ramp_time: float
    cruise_time: float
    shape: str = "quintic"

    # ------------------------------------------------------------------ construction
    @classmethod
    def plan(
        cls,
        length: float,
        v_cruise: float,
        ramp_time: float | None = None,
        a_max: float | None = None,
        j_max: float | None = None,
        shape: str = "quintic",
    ) -> "SpeedProfile":
        """Plan a rest-to-rest profile.

        Parameters
        ----------
        length : float
            Path length to cover [m] (> 0).
        v_cruise : float
            Requested cruise speed [m/s] (> 0).
        ramp_time : float, optional
            Duration of each ramp [s]. If given, ``a_max``/``j_max`` must not be.
        a_max, j_max : float, optional
            Bounds on |acceleration| [m/s^2] and |jerk| [m/s^3]; the shortest ramp that respects
            both is used. At least one of ``ramp_time``, ``a_max``, ``j_max`` is required.
        shape : {"quintic", "cubic"}
            Speed blend polynomial.

        Returns
        -------
        SpeedProfile

        Raises
        ------
        ConfigError
            A parameter is missing, non-positive, non-finite, or the shape is unknown.
        """
        if shape not in _SHAPES:
            raise ConfigError(None, "shape", shape, f"one of {sorted(_SHAPES)}")
        L = _positive("length", length)
        v = _positive("v_cruise", v_cruise)
        Ta = _positive("ramp_time", ramp_time, allow_none=True)
        am = _positive("a_max", a_max, allow_none=True)
        jm = _positive("j_max", j_max, allow_none=True)
        _, ca, cj = _SHAPES[shape]
        if Ta is not None:
            if am is not None or jm is not None:
                raise ConfigError(None, "ramp_time", ramp_time,
                                  "give either ramp_time or a_max/j_max, not both")
            if v * Ta > L:  # too short to cruise: keep the ramp time, lower the speed
                v = L / Ta
        else:
            if am is None and jm is None:
                raise ConfigError(None, "ramp_time", None,
                                  "one of ramp_time, a_max or j_max is required")
            # the distance covered by both ramps, v * Ta(v), grows with v: cap v per bound
            if am is not None:
                v = min(v, math.sqrt(L * am / ca))
            if jm is not None:
                v = min(v, (L / math.sqrt(cj / jm)) ** (2.0 / 3.0))
            Ta = max(ca * v / am if am is not None else 0.0,
                     math.sqrt(cj * v / jm) if jm is not None else 0.0)
        Tc = max(L / v - Ta, 0.0)
        return cls(length=L, v_peak=v, ramp_time=Ta, cruise_time=Tc, shape=shape)

    # ------------------------------------------------------------------ properties
    @property
    def duration(self) -> float:
        """Total duration ``2 Ta + Tc`` [s]."""
        return 2.0 * self.ramp_time + self.cruise_time

    @property
    def a_peak(self) -> float:
        """Largest |acceleration| of the profile [m/s^2]."""
        return _SHAPES[self.shape][1] * self.v_peak / self.ramp_time

    @property
    def j_peak(self) -> float:
        """Largest |jerk| of the profile [m/s^3]."""
        return _SHAPES[self.shape][2] * self.v_peak / self.ramp_time**2

    @property
    def breakpoints(self) -> tuple[float, float, float, float]:
        """Times [s] where the polynomial pieces change: 0, Ta, Ta + Tc, 2 Ta + Tc."""
        Ta, Tc = self.ramp_time, self.cruise_time
        return (0.0, Ta, Ta + Tc, 2 * Ta + Tc)

    # ------------------------------------------------------------------ evaluation
    def _ramp(self, u: np.ndarray):
        """Up-ramp at normalised time u in [0, 1]: (s, sdot, sddot, sdddot)."""
        c = _SHAPES[self.shape][0]
        v, Ta = self.v_peak, self.ramp_time
        P = np.polynomial.polynomial
        ic = P.polyint(c)              # integral of sdot/v over u
        dc = P.polyder(c)
        ddc = P.polyder(dc)
        return (v * Ta * P.polyval(u, ic), v * P.polyval(u, c),
                v / Ta * P.polyval(u, dc), v / Ta**2 * P.polyval(u, ddc))

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate the profile.

        Parameters
        ----------
        t : array_like
            Times [s]; before 0 the parameter is at rest at 0, after :attr:`duration` at rest at
            :attr:`length`.

        Returns
        -------
        s, sdot, sddot, sdddot : ndarray
            Path parameter [m], speed [m/s], acceleration [m/s^2] and jerk [m/s^3], same shape as t.
        """
        t = np.asarray(t, dtype=float)
        Ta, Tc, v, L = self.ramp_time, self.cruise_time, self.v_peak, self.length
        s = np.zeros_like(t)
        sd = np.zeros_like(t)
        sdd = np.zeros_like(t)
        sddd = np.zeros_like(t)
        half = v * Ta / 2.0
        up = (t > 0) & (t < Ta)
        cr = (t >= Ta) & (t <= Ta + Tc)
        dn = (t > Ta + Tc) & (t < 2 * Ta + Tc)
        end = t >= 2 * Ta + Tc
        if np.any(up):
            a, b, c, d = self._ramp(t[up] / Ta)
            s[up], sd[up], sdd[up], sddd[up] = a, b, c, d
        if np.any(cr):
            s[cr] = half + v * (t[cr] - Ta)
            sd[cr] = v
        if np.any(dn):
            # mirror: the down ramp at time t equals the up ramp run backwards from the end
            a, b, c, d = self._ramp((2 * Ta + Tc - t[dn]) / Ta)
            s[dn], sd[dn], sdd[dn], sddd[dn] = L - a, b, -c, d
        s[end] = L
        return s, sd, sdd, sddd

    __call__ = evaluate
