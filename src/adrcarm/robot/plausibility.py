"""Physical plausibility bounds of robot descriptions.

Every number of a robot file has two bands:

* a **hard** band: outside it no real arm exists and the plant would produce non-finite values or
  a meaningless run (a link of 1e30 kg, an encoder of 1e300 counts, a gear ratio of 1e-9). The
  loader refuses the file with a :class:`~adrcarm.errors.ConfigError`;
* a **soft** band: outside it a real arm is unusual but possible (a 4 t link, a 500:1 gear, a
  coarse encoder). The loader warns with a :class:`~adrcarm.errors.PlausibilityWarning`; the
  warning is silenced by ``accept_unusual = true`` at the top of the robot (or drive) file or by
  ``load_robot(..., accept_unusual=True)``.

The bounds and the reason for each are in :data:`BOUNDS` (and the table of docs/robot-files.md).
Sources: the extremes of current industrial practice as published in manufacturers' catalogues
(the heaviest serial arms carry 2.3 t and weigh about 10 t; the longest reach about 4.7 m; servo
motors from 10 W to 50 kW have rotor inertias from ~1e-7 to ~0.1 kg m^2 and torque constants from
~0.005 to ~20 N m/A; harmonic and cycloidal reducers have ratios 30..200, two-stage gearboxes up
to ~500; absolute encoders resolve 2^12 .. 2^32 counts per revolution; current loops close at
0.1 .. 10 kHz), widened by a factor of 2..10 for the soft band and by orders of magnitude for the
hard one, so that no real arm is refused.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, PlausibilityWarning

__all__ = ["Bound", "BOUNDS", "Plausibility", "inertia_size_bound"]


@dataclass(frozen=True)
class Bound:
    """Hard and soft limits of one quantity (``None``: no limit on that side).

    ``hard_lo <= x <= hard_hi`` or the file is refused; ``soft_lo <= x <= soft_hi`` or a warning.
    """

    unit: str
    hard_lo: float | None
    soft_lo: float | None
    soft_hi: float | None
    hard_hi: float | None
    reason: str


#: The bounds, by quantity. Values in SI (kg, m, kg m^2, N m/A, A, rad/s, counts, N m/rad ...).
BOUNDS: dict[str, Bound] = {
    "link_mass": Bound("kg", 0.0, None, 4000.0, 20000.0,
                       "the heaviest serial industrial arms weigh about 10 t in all"),
    "payload_mass": Bound("kg", 0.0, None, 2300.0, 10000.0,
                          "the largest payload of a serial industrial arm is 2.3 t"),
    "length": Bound("m", None, None, 5.0, 20.0,
                    "the longest industrial arms reach about 4.7 m; D-H lengths, COM and tool "
                    "offsets of an arm are below that"),
    "base_offset": Bound("m", None, None, 50.0, 1000.0,
                         "a base pose is where the arm stands in its cell (a track or gantry at "
                         "most some tens of metres)"),
    "angle_limit": Bound("rad", None, None, 8 * math.pi, 200 * math.pi,
                         "a joint with a range beyond a few turns is continuous; give +-a few "
                         "turns (or the range the cables allow)"),
    "qd_max": Bound("rad/s", 0.0, None, 40.0, 1000.0,
                    "the fastest industrial joints (SCARA, delta wrists) turn below 40 rad/s "
                    "(2300 deg/s)"),
    "joint_torque": Bound("N m", 0.0, None, 1e5, 1e7,
                          "the strongest joints of the largest arms (2.3 t payload) give some "
                          "tens of kN m"),
    "motor_speed": Bound("rad/s", None, None, 2100.0, 1.0e5,
                         "eta * qd_max is the motor speed; servo motors run below 20000 rpm "
                         "(2100 rad/s)"),
    "k_m": Bound("N m/A", 1e-4, 1e-3, 50.0, 1e3,
                 "servo motors have torque constants from ~0.005 to ~20 N m/A"),
    "eta": Bound("-", 0.1, 1.0, 1000.0, 1e5,
                 "gear ratios run from 1 (direct drive) to a few hundred (two-stage reducers); "
                 "below 1 is a speed-up, unusual in an arm"),
    "J_m": Bound("kg m^2", 1e-9, 1e-8, 0.5, 10.0,
                 "rotor inertias of 10 W .. 50 kW servo motors lie between ~1e-7 and ~0.1 kg m^2 "
                 "(Table 2 lists 5e-6 .. 1.3e-4)"),
    "J_extra": Bound("kg m^2", 0.0, None, 0.5, 10.0,
                     "the inertia a motor drives besides its rotor (reducer input stage, brake) is "
                     "of the rotor's order"),
    "i_rated": Bound("A", 1e-3, 0.02, 1000.0, 1e4,
                     "servo motors' rated currents run from ~0.05 A to some hundred A"),
    "i_peak": Bound("A", 1e-3, 0.05, 2000.0, 1e4,
                    "servo drive peak currents run from ~0.1 A to some hundred A"),
    "current_bandwidth": Bound("rad/s", 1.0, 2 * math.pi * 50, 2 * math.pi * 20e3, 1e6,
                               "closed current loops of servo drives reach 0.1 .. 10 kHz "
                               "(2 pi x 1 kHz is typical)"),
    "encoder_counts": Bound("counts/rev", 4.0, 256.0, 2.0**32, 2.0**40,
                            "motor encoders resolve 2^10 .. 2^32 counts per revolution; fewer "
                            "than 4 cannot measure a direction"),
    "gear_stiffness": Bound("N m/rad", 1.0, 10.0, 1e8, 1e10,
                            "harmonic and cycloidal reducers of arms from 1 kg to 2 t payload "
                            "have 1e2 .. 1e7 N m/rad"),
    "gear_damping": Bound("N m s/rad", 0.0, None, 1e5, 1e7,
                          "structural damping of a gear is a small fraction of its stiffness "
                          "times a second"),
    "friction_torque": Bound("N m", 0.0, None, 1e4, 1e6,
                             "joint friction of the largest arms is some kN m at most"),
    "viscous": Bound("N m s/rad", 0.0, None, 1e4, 1e6,
                     "viscous friction of the largest arms is some kN m s/rad at most"),
    "stribeck_velocity": Bound("rad/s", 1e-6, 1e-4, 100.0, 1e4,
                               "the Stribeck speed of lubricated gears is 1e-3 .. 1 rad/s"),
    "smoothing_velocity": Bound("rad/s", 1e-7, 1e-6, 1.0, 100.0,
                                "the tanh regularisation must stay below the speeds of interest "
                                "and above 1e-7 rad/s, where the friction slope Fc / v_eps "
                                "would overwhelm the implicit integrator"),
}


def inertia_size_bound(mass: float, size: float) -> float:
    """Largest principal moment [kg m^2] of a body of ``mass`` [kg] inside a ball of radius
    ``size`` [m] about its COM: ``mass * size**2`` (every mass element is at most ``size`` from
    any axis through the COM)."""
    return mass * size * size


class Plausibility:
    """Checks values of one file against :data:`BOUNDS`.

    Parameters
    ----------
    file : str
        File named in the messages.
    accept_unusual : bool
        Silence the soft-band warnings.
    """

    def __init__(self, file, accept_unusual: bool = False):
        self.file = str(file)
        self.accept_unusual = bool(accept_unusual)

    def check(self, key: str, value, quantity: str, *, shown=None, scale: float = 1.0) -> None:
        """Check one number or an array (``key[i]`` is named for arrays).

        ``value`` is in SI; ``shown`` (default ``value``) in the file's units, and ``scale`` the
        factor from the file's unit to SI (for the message).
        """
        b = BOUNDS[quantity]
        arr = np.atleast_1d(np.asarray(value, dtype=float))
        disp = np.atleast_1d(np.asarray(value if shown is None else shown, dtype=float))
        scalar = np.ndim(value) == 0
        mag = np.abs(arr) if quantity in ("length", "base_offset", "angle_limit") else arr
        for i, x in enumerate(mag):
            if math.isinf(x) and quantity in ("qd_max", "gear_stiffness", "motor_speed"):
                continue  # "no limit" / rigid, documented
            k = key if scalar else f"{key}[{i}]"
            v = disp[i] if i < disp.size else arr[i]
            absq = quantity in ("length", "base_offset", "angle_limit")
            rng = self._range(b.hard_lo, b.hard_hi, b.unit, scale, absq)
            if b.hard_lo is not None and x < b.hard_lo:
                raise ConfigError(self.file, k, float(v),
                                  f"a value {rng} ({b.reason})")
            if b.hard_hi is not None and x > b.hard_hi:
                raise ConfigError(self.file, k, float(v),
                                  f"a value {rng} ({b.reason})")
            low = b.soft_lo is not None and x < b.soft_lo
            high = b.soft_hi is not None and x > b.soft_hi
            if (low or high) and not self.accept_unusual:
                self.warn(k, float(v), f"unusual for a real arm: usually "
                          f"{self._range(b.soft_lo, b.soft_hi, b.unit, scale, absq)} ({b.reason})")

    def warn(self, key, value, message) -> None:
        """Warn about an unusual value (unless ``accept_unusual``)."""
        if self.accept_unusual:
            return
        warnings.warn(PlausibilityWarning(
            f"{self.file}: {key} = {value!r}: {message}; if it is meant, put "
            "'accept_unusual = true' at the top of the file (or pass accept_unusual=True)"),
            stacklevel=4)

    def refuse(self, key, value, expected) -> ConfigError:
        return ConfigError(self.file, key, value, expected)

    @staticmethod
    def _range(lo, hi, unit, scale, absolute=False):
        def f(x):
            return f"{x / scale:.3g}"
        u = "" if scale != 1.0 or unit == "-" else f" {unit}"
        if lo is None:
            return f"with |x| <= {f(hi)}{u}" if absolute else f"<= {f(hi)}{u}"
        if hi is None:
            return f">= {f(lo)}{u}"
        return f"in [{f(lo)}, {f(hi)}]{u}"

    def inertia(self, key, mass, I, size, raw=None, *, mass_for_bound=None) -> None:
        """Principal moments of ``I`` (3, 3) [kg m^2] against ``mass * size**2``."""
        I = np.asarray(I, dtype=float)
        if not np.any(I):
            return
        m = mass if mass > 0 else (mass_for_bound or 0.0)
        bound = inertia_size_bound(m, size)
        ev = np.linalg.eigvalsh(I)
        if ev[-1] > bound * (1 + 1e-9):
            who = f"mass {mass:g} kg" if mass > 0 else \
                f"the arm's total mass {m:g} kg (the link itself has none)"
            raise ConfigError(self.file, key, raw if raw is not None else I.tolist(),
                              f"principal moments {np.round(ev, 6).tolist()} kg m^2: at most "
                              f"mass x size^2 = {bound:.4g} kg m^2 ({who}, the arm's size "
                              f"{size:.3g} m: no part of the body is further from its COM); "
                              "check the units (kg m^2, not kg mm^2 or g cm^2)")
