"""Tracking, contour and repeatability metrics: plain functions on arrays.

SI throughout (m, rad, s); a field or function whose name ends in ``_mm`` is in millimetres.
Functions return small frozen dataclasses.

Repeatability follows the paper's Eq. 39-40 (distance ``t_i`` of each attained point to the
*commanded* point, and ``delta`` = sample standard deviation of the ``t_i``, divisor ``n - 1``) and,
separately, ISO 9283 pose repeatability ``RP = l_bar + 3 S_l`` where ``l_j`` is the distance of each
attained point to the *barycentre* of the attained points. :data:`TABLE3` holds the paper's
Table 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

__all__ = [
    "CartesianError", "ContourError", "JointError", "Repeatability", "TABLE3", "Table3",
    "Transient", "cartesian_error", "cartesian_error_points", "contour_error",
    "circle_errors", "encoder_points", "joint_error", "tool_points", "polyline_distance", "repeatability",
    "startup_transient",
]


# ---------------------------------------------------------------------- joint error
@dataclass(frozen=True)
class JointError:
    """Per-joint tracking error.

    Attributes
    ----------
    max_abs : (n,) rad, largest |q - q_ref| per joint.
    rms : (n,) rad, root mean square of q - q_ref per joint.
    """

    max_abs: np.ndarray
    rms: np.ndarray


def _window(t, lo, hi, N):
    if t is None:
        return slice(None)
    t = np.asarray(t, dtype=float)
    if len(t) != N:
        raise ValueError(f"t has {len(t)} samples, the signal {N}")
    m = np.ones(N, dtype=bool)
    if lo is not None:
        m &= t >= lo
    if hi is not None:
        m &= t <= hi
    return m


def joint_error(q, q_ref, t=None, t_from: float | None = None,
                t_to: float | None = None) -> JointError:
    """Max and RMS of the joint tracking error.

    Parameters
    ----------
    q, q_ref : (N, n) rad
        Measured (e.g. ``y_motor / eta``) and reference joint positions at the same instants.
    t : (N,) s, optional
        Sample times, only needed with ``t_from``/``t_to`` to restrict the window.
    t_from, t_to : float, optional
        Window [s] (inclusive).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    q_ref = np.atleast_2d(np.asarray(q_ref, dtype=float))
    if q.shape != q_ref.shape:
        raise ValueError(f"q {q.shape} and q_ref {q_ref.shape} differ in shape")
    e = (q - q_ref)[_window(t, t_from, t_to, len(q))]
    return JointError(max_abs=np.max(np.abs(e), axis=0), rms=np.sqrt(np.mean(e**2, axis=0)))


# ---------------------------------------------------------------------- Cartesian error
@dataclass(frozen=True)
class CartesianError:
    """End-point position error.

    Attributes
    ----------
    error : (N,) m, |x - x_ref| per sample.
    max_mm, rms_mm : float, mm.
    """

    error: np.ndarray
    max_mm: float
    rms_mm: float


def encoder_points(robot, y_motor, eta=None, stride: int = 1) -> np.ndarray:
    """Tool points [m] from measured encoders: ``q = y_motor / eta``, then ``robot.fk(q)``.

    Parameters
    ----------
    robot : Robot
    y_motor : (N, n) motor rad (measured encoder signal).
    eta : (n,), optional
        Gear ratios (default ``robot.drives.eta``).
    stride : int
        Use every ``stride``-th sample.

    Returns
    -------
    (ceil(N / stride), 3) m
    """
    y = np.atleast_2d(np.asarray(y_motor, dtype=float))[::stride]
    eta = np.asarray(robot.drives.eta if eta is None else eta, dtype=float)
    return tool_points(robot, y / eta)


def tool_points(robot, q, stride: int = 1) -> np.ndarray:
    """Tool points [m] of joint angles ``q`` (N, n), the translation of ``robot.fk`` at each
    row (``robot.frame_positions``): (ceil(N / stride), 3)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))[::stride]
    return robot.frame_positions(q)


def cartesian_error_points(x, x_ref) -> CartesianError:
    """Distance between measured and reference tool points at the same instants.

    Parameters
    ----------
    x, x_ref : (N, 3) m
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    x_ref = np.atleast_2d(np.asarray(x_ref, dtype=float))
    if x.shape != x_ref.shape:
        raise ValueError(f"x {x.shape} and x_ref {x_ref.shape} differ in shape")
    e = np.linalg.norm(x - x_ref, axis=1)
    return CartesianError(error=e, max_mm=float(e.max() * 1e3),
                          rms_mm=float(np.sqrt(np.mean(e**2)) * 1e3))


def cartesian_error(robot, y_motor, x_ref, eta=None, stride: int = 1) -> CartesianError:
    """End-point error from the MEASURED encoders through FK against the reference point.

    Parameters
    ----------
    robot : Robot
    y_motor : (N, n) motor rad, measured encoder signal (``SimResult["y_motor"]``).
    x_ref : (N, 3) m, reference tool point at the same instants (``JointReference.x``).
    eta : (n,), optional, gear ratios (default ``robot.drives.eta``).
    stride : int, evaluate every ``stride``-th sample.
    """
    x = encoder_points(robot, y_motor, eta, stride)
    return cartesian_error_points(x, np.asarray(x_ref, dtype=float)[::stride])


# ---------------------------------------------------------------------- contour error
@dataclass(frozen=True)
class ContourError:
    """Distance of measured points to the path (not to the reference point of the instant).

    Attributes
    ----------
    distance : (N,) m.
    max_mm, rms_mm : float, mm.
    """

    distance: np.ndarray
    max_mm: float
    rms_mm: float


def polyline_distance(points, polyline) -> np.ndarray:
    """Distance [m] from points ``(N, 3)`` to a dense polyline ``(M, 3)`` (segments between
    consecutive vertices). Exact for the polyline; near the nearest vertices only, so the
    polyline must be dense compared with the distances measured."""
    P = np.atleast_2d(np.asarray(points, dtype=float))
    V = np.atleast_2d(np.asarray(polyline, dtype=float))
    if len(V) == 1:
        return np.linalg.norm(P - V[0], axis=1)
    k = min(4, len(V))
    _, idx = cKDTree(V).query(P, k=k)
    idx = np.atleast_2d(idx.reshape(len(P), -1))
    best = np.full(len(P), np.inf)
    for j in range(idx.shape[1]):
        for off in (-1, 0):  # the segments before and after vertex idx
            i0 = np.clip(idx[:, j] + off, 0, len(V) - 2)
            a, b = V[i0], V[i0 + 1]
            ab = b - a
            den = np.einsum("ij,ij->i", ab, ab)
            u = np.where(den > 0, np.einsum("ij,ij->i", P - a, ab) / np.where(den > 0, den, 1), 0)
            u = np.clip(u, 0.0, 1.0)
            d = np.linalg.norm(P - (a + u[:, None] * ab), axis=1)
            best = np.minimum(best, d)
    return best


def contour_error(points, path, n_polyline: int = 20001) -> ContourError:
    """Distance from measured points to a path.

    Parameters
    ----------
    points : (N, 3) m, measured tool points.
    path : a :class:`~adrcarm.traj.paths.Path` (exact distance through ``path.distance``, e.g.
        to the circle), or an ``(M, 3)`` polyline [m].
    n_polyline : int, vertices used if ``path`` has no exact ``distance``.
    """
    P = np.atleast_2d(np.asarray(points, dtype=float))
    if hasattr(path, "distance"):
        try:
            d = np.asarray(path.distance(P), dtype=float)
        except NotImplementedError:
            d = polyline_distance(P, path.polyline(n_polyline))
    else:
        d = polyline_distance(P, path)
    return ContourError(distance=d, max_mm=float(d.max() * 1e3),
                        rms_mm=float(np.sqrt(np.mean(d**2)) * 1e3))


# ---------------------------------------------------------------------- start-up transient
@dataclass(frozen=True)
class Transient:
    """Start-up transient of an error signal.

    Attributes
    ----------
    max_during_ramp : float, largest |error| in ``[t_start, t_ramp_end]`` (unit of the error).
    settling_time : float, s after ``t_start`` from which |error| stays inside ``band`` until
        the end of the window (``inf`` if it never does; 0 if it is always inside).
    band : float, the band used.
    """

    max_during_ramp: float
    settling_time: float
    band: float


def startup_transient(t, error, t_ramp_end: float, band: float, t_start: float = 0.0,
                      t_end: float | None = None) -> Transient:
    """Start-up transient: peak error during the first ramp and settling time into a band.

    Parameters
    ----------
    t : (N,) s.
    error : (N,) or (N, k); a 2-D error is reduced to its largest |component| per sample (pass a
        Cartesian error magnitude or one joint's error).
    t_ramp_end : float, s, end of the first acceleration ramp
        (:attr:`CartesianTrajectory.first_ramp_end`).
    band : float, > 0, the settling band (unit of the error).
    t_start : float, s, start of the motion.
    t_end : float, optional, s, end of the window for settling (default: the last sample).
    """
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(error, dtype=float))
    if e.ndim == 2:
        e = e.max(axis=1)
    if len(e) != len(t):
        raise ValueError(f"t has {len(t)} samples, error {len(e)}")
    ramp = (t >= t_start) & (t <= t_ramp_end)
    peak = float(e[ramp].max()) if np.any(ramp) else 0.0
    win = (t >= t_start) & (t <= (t[-1] if t_end is None else t_end))
    tw, ew = t[win], e[win]
    outside = np.nonzero(ew > band)[0]
    if len(outside) == 0:
        settle = 0.0
    elif outside[-1] == len(ew) - 1:
        settle = math.inf
    else:
        settle = float(tw[outside[-1] + 1] - t_start)
    return Transient(max_during_ramp=peak, settling_time=settle, band=float(band))


# ---------------------------------------------------------------------- repeatability
@dataclass(frozen=True)
class Repeatability:
    """Position repeatability (lengths in the unit of the input points).

    Attributes
    ----------
    t_i : (n,) distance of each attained point to the commanded point (Eq. 39).
    t_mean : mean of ``t_i``.
    delta : sample standard deviation of ``t_i``, divisor ``n - 1`` (Eq. 40).
    three_delta : ``3 delta`` (the paper's Table 3 last row).
    barycentre : (3,) mean of the attained points.
    l : (n,) distance of each attained point to the barycentre (ISO 9283).
    rp_iso : ``l_bar + 3 S_l`` (ISO 9283 pose repeatability).
    accuracy_iso : distance barycentre - commanded point (ISO 9283 pose accuracy AP).
    """

    t_i: np.ndarray
    t_mean: float
    delta: float
    three_delta: float
    barycentre: np.ndarray
    l: np.ndarray
    rp_iso: float
    accuracy_iso: float


def repeatability(points, commanded) -> Repeatability:
    """Repeatability of ``n >= 2`` attained points ``(n, 3)`` about a ``commanded`` point (3,).

    Works in any length unit (the result is in the unit of the input).
    """
    P = np.atleast_2d(np.asarray(points, dtype=float))
    c = np.asarray(commanded, dtype=float).reshape(3)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) < 2:
        raise ValueError(f"points must be (n >= 2, 3), got {P.shape}")
    t_i = np.linalg.norm(P - c, axis=1)
    delta = float(np.std(t_i, ddof=1))
    bary = P.mean(axis=0)
    l = np.linalg.norm(P - bary, axis=1)
    return Repeatability(t_i=t_i, t_mean=float(t_i.mean()), delta=delta, three_delta=3 * delta,
                         barycentre=bary, l=l, rp_iso=float(l.mean() + 3 * np.std(l, ddof=1)),
                         accuracy_iso=float(np.linalg.norm(bary - c)))


@dataclass(frozen=True)
class Table3:
    """The paper's Table 3 (20 stops at A, w = 2 rad/s), in mm as printed."""

    x_mm: np.ndarray
    y_mm: np.ndarray
    z_mm: np.ndarray
    t_mm: np.ndarray
    commanded_mm: np.ndarray
    delta_mm: float
    three_delta_mm: float

    @property
    def points_mm(self) -> np.ndarray:
        """(20, 3) attained points [mm]."""
        return np.column_stack([self.x_mm, self.y_mm, self.z_mm])

    @property
    def points(self) -> np.ndarray:
        """(20, 3) attained points [m]."""
        return self.points_mm * 1e-3


_T3 = np.array([
    [376.505, 0.004, 331.008, 0.010], [376.497, 0.002, 331.001, 0.003],
    [376.495, -0.006, 331.004, 0.008], [376.497, 0.004, 331.004, 0.006],
    [376.505, 0.001, 330.994, 0.008], [376.502, 0.007, 331.005, 0.009],
    [376.501, -0.005, 331.002, 0.005], [376.503, -0.003, 330.992, 0.009],
    [376.492, -0.004, 331.003, 0.009], [376.494, -0.004, 330.995, 0.009],
    [376.505, 0.007, 331.005, 0.010], [376.508, 0.002, 330.998, 0.008],
    [376.501, 0.009, 331.005, 0.010], [376.498, 0.005, 331.002, 0.006],
    [376.505, 0.005, 330.998, 0.007], [376.501, -0.004, 330.995, 0.006],
    [376.502, 0.003, 331.006, 0.007], [376.503, 0.010, 330.999, 0.010],
    [376.498, -0.005, 331.001, 0.005], [376.502, 0.007, 331.003, 0.007],
])
_T3.flags.writeable = False

#: The paper's Table 3. Eq. 40 applied to it gives delta = 0.00189 mm (t_i from Eq. 39) or
#: 0.00198 mm (the printed t_i), not the printed 0.0079 mm, which equals the *mean* of the t_i
#: (0.00789 mm); ISO 9283 RP of the same points is 0.0137 mm. See docs/trajectories.md.
TABLE3 = Table3(x_mm=_T3[:, 0], y_mm=_T3[:, 1], z_mm=_T3[:, 2], t_mm=_T3[:, 3],
                commanded_mm=np.array([376.5, 0.0, 331.0]), delta_mm=0.0079,
                three_delta_mm=0.0237)


# ---------------------------------------------------------------------- errors on a circle
def circle_errors(ref_xyz_mm, xyz_mm) -> dict | None:
    """The end-point error on a circular path, split where it lives; ``None`` if not a circle.

    The circle (centre ``c``, unit normal ``n``, radius ``R``) is fitted to the moving samples
    of the reference (a plane by SVD, then an algebraic least-squares circle in it). With ``u``
    pointing from ``c`` to the first moving reference point and ``v = n x u`` the direction of
    travel, each sample gives: ``angle_deg`` the reference's path angle from that start point
    (0-360, NaN while the reference stands still and at each wrap); ``radial_mm`` the actual
    point's distance from the axis minus the reference's (> 0: outside the circle); ``axial_mm``
    ``(p - p_ref) . n`` (out of the plane); ``along_mm`` ``R`` times the angle the actual point
    is ahead of the reference (< 0: lagging). A fit whose points leave the circle or the plane by
    more than 2 % of ``R`` returns ``None``.
    """
    ref = np.asarray(ref_xyz_mm, dtype=float)
    act = np.asarray(xyz_mm, dtype=float)
    if ref.shape != act.shape or ref.ndim != 2 or ref.shape[1] != 3 or len(ref) < 10:
        return None
    fin = np.all(np.isfinite(ref), axis=1)
    step = np.zeros(len(ref))
    step[1:] = np.linalg.norm(np.diff(ref, axis=0), axis=1)
    extent = float(np.max(np.ptp(ref[fin], axis=0))) if fin.sum() > 1 else 0.0
    if not extent > 0:
        return None
    moving = fin & ((step > 1e-9 * extent) | (np.roll(step, -1) > 1e-9 * extent))
    moving &= np.isfinite(step) & np.isfinite(np.roll(step, -1))
    pts = ref[moving]
    if len(pts) < 10:
        return None
    c0 = pts.mean(axis=0)
    _, s, vt = np.linalg.svd(pts - c0, full_matrices=False)
    e1, e2, n = vt
    xy = np.column_stack([(pts - c0) @ e1, (pts - c0) @ e2])
    A = np.column_stack([2 * xy, np.ones(len(xy))])
    (a, b, cc), *_ = np.linalg.lstsq(A, (xy ** 2).sum(axis=1), rcond=None)
    R = math.sqrt(max(cc + a * a + b * b, 0.0))
    if not R > 0:
        return None
    centre = c0 + a * e1 + b * e2
    rad = np.linalg.norm(xy - [a, b], axis=1)
    out_of_plane = np.abs((pts - c0) @ n)
    if np.max(np.abs(rad - R)) > 0.02 * R or np.max(out_of_plane) > 0.02 * R:
        return None
    first = pts[0] - centre
    u = first - (first @ n) * n
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    ahead = pts[min(len(pts) - 1, max(1, len(pts) // 20))] - centre
    if ahead @ v < 0:  # travel the other way round: flip the normal so v points along the path
        n, v = -n, -v

    def polar(p):
        d = p - centre
        x, y = d @ u, d @ v
        return np.hypot(x, y), np.arctan2(y, x), d @ n

    r_ref, th_ref, z_ref = polar(ref)
    r_act, th_act, z_act = polar(act)
    th = np.full(len(ref), np.nan)
    th[moving] = np.unwrap(th_ref[moving])
    th -= th[moving][0]  # the start point is angle 0 by construction of u; remove its rounding
    th[(th < 0) & (th > -1e-9)] = 0.0
    angle = np.degrees(np.mod(th, 2 * np.pi))
    wraps = np.zeros(len(ref), dtype=bool)
    wraps[1:] = np.abs(np.diff(angle)) > 180
    angle[wraps] = np.nan
    angle[~moving] = np.nan
    dth = np.angle(np.exp(1j * (th_act - th_ref)))
    return {"angle_deg": angle, "radial_mm": r_act - r_ref, "axial_mm": z_act - z_ref,
            "along_mm": R * dth, "centre_mm": centre, "normal": n, "radius_mm": R, "moving": moving}
