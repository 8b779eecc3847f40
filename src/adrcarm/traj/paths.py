"""Geometric paths parametrised by arc length ``s`` [m]: lines, arcs, circles, sequences.

Every path has ``length`` [m] and ``evaluate(s) -> (p, dp, ddp)``: position [m], unit tangent
``dp/ds`` [-] and curvature vector ``d^2p/ds^2`` [1/m], each of shape ``(N, 3)``. Given a speed
profile ``s(t), sdot, sddot``, :meth:`Path.kinematics` returns position, velocity
``v = p' sdot`` and acceleration ``a = p'' sdot^2 + p' sddot`` of the point.

``distance(points)`` is the exact Euclidean distance from points to the path (used for contour
error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import TrajectoryError

_EPS_LEN = 1e-9  # m: shortest path piece accepted


def _vec3(name: str, p) -> np.ndarray:
    a = np.asarray(p, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise TrajectoryError(f"{name} must be a finite 3-vector in m, got {p!r}")
    return a


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


class Path:
    """Base class of arc-length parametrised paths (see the module docstring)."""

    length: float

    @property
    def start(self) -> np.ndarray:
        """Start point [m]."""
        return self.evaluate(np.array([0.0]))[0][0]

    @property
    def end(self) -> np.ndarray:
        """End point [m]."""
        return self.evaluate(np.array([self.length]))[0][0]

    def evaluate(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def point(self, s) -> np.ndarray:
        """Positions ``(N, 3)`` [m] at arc lengths ``s`` [m]."""
        return self.evaluate(s)[0]

    def tangent(self, s) -> np.ndarray:
        """Unit tangents ``(N, 3)`` at arc lengths ``s`` [m]."""
        return self.evaluate(s)[1]

    def kinematics(self, s, sd, sdd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position [m], velocity [m/s], acceleration [m/s^2] of the point, each ``(N, 3)``.

        Parameters
        ----------
        s, sd, sdd : array_like (N,)
            Arc length [m], its rate [m/s] and second derivative [m/s^2].
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        sd = np.atleast_1d(np.asarray(sd, dtype=float))[:, None]
        sdd = np.atleast_1d(np.asarray(sdd, dtype=float))[:, None]
        p, dp, ddp = self.evaluate(s)
        return p, dp * sd, ddp * sd**2 + dp * sdd

    def polyline(self, n: int = 2001) -> np.ndarray:
        """``n`` points ``(n, 3)`` [m] evenly spaced in arc length, ends included."""
        return self.point(np.linspace(0.0, self.length, n))

    def distance(self, points) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError


@dataclass(frozen=True)
class Line(Path):
    """Straight segment from ``p0`` to ``p1`` [m]."""

    p0: np.ndarray
    p1: np.ndarray
    length: float = field(init=False)
    direction: np.ndarray = field(init=False)

    def __post_init__(self):
        p0, p1 = _vec3("Line p0", self.p0), _vec3("Line p1", self.p1)
        L = float(np.linalg.norm(p1 - p0))
        if L < _EPS_LEN:
            raise TrajectoryError(f"Line of zero length: p0 = p1 = {p0 * 1e3} mm")
        object.__setattr__(self, "p0", p0)
        object.__setattr__(self, "p1", p1)
        object.__setattr__(self, "length", L)
        object.__setattr__(self, "direction", (p1 - p0) / L)

    def evaluate(self, s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        p = self.p0 + s[:, None] * self.direction
        dp = np.broadcast_to(self.direction, p.shape).copy()
        return p, dp, np.zeros_like(p)

    def distance(self, points):
        P = np.atleast_2d(np.asarray(points, dtype=float))
        u = np.clip((P - self.p0) @ self.direction, 0.0, self.length)
        return np.linalg.norm(P - (self.p0 + u[:, None] * self.direction), axis=1)


@dataclass(frozen=True)
class Arc(Path):
    """Circular arc of ``angle`` [rad] about ``normal`` (right hand), starting at ``start_point``.

    Parameters
    ----------
    centre : (3,) m
    start_point : (3,) m, at distance ``radius`` from the centre.
    normal : (3,) unit axis; the point moves by positive rotation about it.
    angle : rad, > 0 (``2 pi`` for a full circle; more for several turns).
    """

    centre: np.ndarray
    start_point: np.ndarray
    normal: np.ndarray
    angle: float
    radius: float = field(init=False)
    length: float = field(init=False)
    e1: np.ndarray = field(init=False)
    e2: np.ndarray = field(init=False)

    def __post_init__(self):
        c = _vec3("Arc centre", self.centre)
        a = _vec3("Arc start_point", self.start_point)
        n = _vec3("Arc normal", self.normal)
        if np.linalg.norm(n) < 1e-12:
            raise TrajectoryError("Arc normal must be non-zero")
        n = _unit(n)
        r_vec = a - c
        r = float(np.linalg.norm(r_vec))
        if r < _EPS_LEN:
            raise TrajectoryError(f"Arc radius is zero (start point = centre = {c * 1e3} mm)")
        if abs(r_vec @ n) > 1e-9 * max(1.0, r):
            raise TrajectoryError("Arc start point is not in the plane normal to `normal` "
                                  "through the centre")
        try:
            ok = math.isfinite(self.angle) and self.angle > 0
        except (TypeError, OverflowError):
            ok = False
        if not ok:
            raise TrajectoryError(f"Arc angle must be > 0 rad, got {self.angle!r}")
        e1 = r_vec / r
        for k, v in (("centre", c), ("start_point", a), ("normal", n), ("radius", r),
                     ("length", r * float(self.angle)), ("e1", e1), ("e2", np.cross(n, e1))):
            object.__setattr__(self, k, v)
        object.__setattr__(self, "angle", float(self.angle))

    @classmethod
    def through(cls, p0, pm, p1) -> "Arc":
        """The arc that starts at ``p0``, passes through ``pm`` and ends at ``p1`` [m]."""
        c, n, r = circle_through(p0, pm, p1)
        arc = cls(centre=c, start_point=_vec3("p0", p0), normal=n, angle=2 * math.pi)
        return cls(centre=c, start_point=arc.start_point, normal=n, angle=arc.angle_of(p1))

    def angle_of(self, p) -> float:
        """Angle [rad] in [0, 2 pi) of point ``p`` measured from the start about the normal."""
        d = _vec3("p", p) - self.centre
        return float(math.atan2(d @ self.e2, d @ self.e1) % (2 * math.pi))

    def evaluate(self, s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        th = (s / self.radius)[:, None]
        c, sn = np.cos(th), np.sin(th)
        radial = c * self.e1 + sn * self.e2           # unit vector centre -> point
        tang = -sn * self.e1 + c * self.e2            # unit tangent
        return self.centre + self.radius * radial, tang, -radial / self.radius

    def distance(self, points):
        P = np.atleast_2d(np.asarray(points, dtype=float))
        d = P - self.centre
        h = d @ self.normal
        q = d - h[:, None] * self.normal
        rho = np.linalg.norm(q, axis=1)
        out = np.sqrt((rho - self.radius) ** 2 + h**2)
        if self.angle < 2 * math.pi:
            phi = np.arctan2(q @ self.e2, q @ self.e1) % (2 * math.pi)
            outside = (phi > self.angle) | (rho == 0.0)
            if np.any(outside):
                ends = np.minimum(np.linalg.norm(P[outside] - self.start, axis=1),
                                  np.linalg.norm(P[outside] - self.end, axis=1))
                out[outside] = np.where(rho[outside] == 0.0, out[outside], ends)
        return out


class Circle(Arc):
    """A full circle (one revolution, or ``turns`` of them) starting at ``start_point``."""

    def __init__(self, centre, start_point, normal, turns: float = 1.0):
        try:
            angle = 2 * math.pi * float(turns)
        except (TypeError, ValueError, OverflowError):
            raise TrajectoryError(f"Circle turns must be a number > 0, got {turns!r}") from None
        super().__init__(centre=centre, start_point=start_point, normal=normal, angle=angle)

    @classmethod
    def through(cls, A, B, C, turns: float = 1.0) -> "Circle":
        """The circle through ``A``, ``B``, ``C`` [m], travelled A -> B -> C -> A from ``A``.

        For the paper's points A = (376.5, 0, 331), B = (396.5, 20, 331), C = (416.5, 0, 331) mm
        the centre is (396.5, 0, 331) mm, the radius 20 mm and the normal -z: the motion is
        clockwise seen from above (looking down -z), as the paper says.
        """
        c, n, _ = circle_through(A, B, C)
        return cls(centre=c, start_point=_vec3("A", A), normal=n, turns=turns)


def circle_through(A, B, C) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre [m], unit normal and radius [m] of the circle through three points.

    The normal is oriented so that positive rotation about it carries ``A`` to ``B`` to ``C``
    (i.e. along ``(B - A) x (C - A)``).

    Raises
    ------
    TrajectoryError
        The points are (nearly) collinear or coincident.
    """
    A, B, C = _vec3("A", A), _vec3("B", B), _vec3("C", C)
    a, b = A - C, B - C
    axb = np.cross(a, b)
    nn = float(axb @ axb)
    scale = max(float(a @ a), float(b @ b), 1e-300)
    if nn < 1e-18 * scale**2:
        raise TrajectoryError(f"circle through collinear or coincident points: "
                              f"A = {A * 1e3}, B = {B * 1e3}, C = {C * 1e3} mm")
    centre = C + np.cross((a @ a) * b - (b @ b) * a, axb) / (2.0 * nn)
    normal = _unit(np.cross(B - A, C - A))
    return centre, normal, float(np.linalg.norm(A - centre))


class PathSequence(Path):
    """Paths joined end to start, parametrised by the cumulative arc length.

    A sequence is only position-continuous; at a corner (tangent jump) the point must stop, so
    drive a sequence with corners as several rest-to-rest moves instead (see
    :func:`adrcarm.traj.trajectory.concatenate`).
    """

    def __init__(self, paths, tol: float = 1e-9):
        paths = list(paths)
        if not paths:
            raise TrajectoryError("PathSequence needs at least one path")
        for i in range(1, len(paths)):
            gap = float(np.linalg.norm(paths[i].start - paths[i - 1].end))
            if gap > tol:
                raise TrajectoryError(f"PathSequence: piece {i} starts {gap * 1e3:.6f} mm away "
                                      f"from the end of piece {i - 1}")
        self.paths = paths
        self.offsets = np.concatenate([[0.0], np.cumsum([p.length for p in paths])])
        self.length = float(self.offsets[-1])

    def evaluate(self, s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        idx = np.clip(np.searchsorted(self.offsets, s, side="right") - 1, 0, len(self.paths) - 1)
        p = np.empty((len(s), 3))
        dp, ddp = np.empty_like(p), np.empty_like(p)
        for i, path in enumerate(self.paths):
            m = idx == i
            if np.any(m):
                p[m], dp[m], ddp[m] = path.evaluate(s[m] - self.offsets[i])
        return p, dp, ddp

    def distance(self, points):
        P = np.atleast_2d(np.asarray(points, dtype=float))
        return np.min([p.distance(P) for p in self.paths], axis=0)
