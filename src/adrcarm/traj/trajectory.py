"""Cartesian trajectories of the tool point, sampled at the simulator tick.

A :class:`CartesianTrajectory` is a sequence of *segments*, each either a rest (hold) or a
rest-to-rest move along a :class:`~adrcarm.traj.paths.Path` with a
:class:`~adrcarm.traj.profiles.SpeedProfile`. Every segment starts on a tick; a move's duration is
rounded up to whole ticks (the point is at rest for the fraction of a tick left over).

The paper's experiment: :func:`circle_trajectory` (or :func:`paper_circle`) at angular speed ``w``
[rad/s] about the centre, tool speed ``w * radius``, one revolution A -> B -> C -> A per cycle,
``cycles`` cycles separated by a dwell at A.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import ConfigError, TrajectoryError
from ..tick import TICK
from .paths import Arc, Circle, Line, Path
from .profiles import SpeedProfile

#: the default sample period [s]: the simulator tick (:data:`adrcarm.tick.TICK`)
DT_DEFAULT = TICK

#: The paper's points A, B, C (Sec. 4) in m, and the circle's centre through them (the printed
#: O = (396.5, 20, 331) mm equals B, a typo; docs/trajectories.md).
PAPER_A = np.array([376.5, 0.0, 331.0]) * 1e-3
PAPER_B = np.array([396.5, 20.0, 331.0]) * 1e-3
PAPER_C = np.array([416.5, 0.0, 331.0]) * 1e-3
PAPER_CENTRE = np.array([396.5, 0.0, 331.0]) * 1e-3
#: Ramp time [s] used by default for the paper's circle (the paper does not give one).
PAPER_RAMP_TIME = 0.25
#: Most samples a trajectory may have: 3e6, i.e. 600 s at the 200 us tick, eight times the
#: paper's longest run (20 repeatability cycles at w = 2 rad/s, about 75 s). The trajectory and its
#: joint reference then take about 1.3 GB; a longer request (``w = 1e-300`` asks for 1e301 s) is
#: refused before anything is allocated.
MAX_SAMPLES = 3_000_000


@dataclass(frozen=True)
class Segment:
    """One piece of a Cartesian trajectory.

    Attributes
    ----------
    kind : ``"hold"`` or ``"move"``.
    k0, k1 : first and one-past-last sample index of the segment in the trajectory.
    path : the path (moves), else None.
    profile : the speed profile (moves), else None.
    """

    kind: str
    k0: int
    k1: int
    path: Path | None = None
    profile: SpeedProfile | None = None


@dataclass(frozen=True)
class CartesianTrajectory:
    """Tool-point trajectory sampled uniformly.

    Attributes
    ----------
    t : (N,) s, ``t[k] = k dt``.
    x, v, a : (N, 3) tool point position [m], velocity [m/s], acceleration [m/s^2], base frame.
    R : (N, 3, 3) tool orientation, or None = "hold the orientation of the start pose" (filled in
        by :func:`~adrcarm.traj.joint.joint_reference` from FK at the seed).
    w, alpha : (N, 3) angular velocity [rad/s] and acceleration [rad/s^2] in base axes.
    segments : the holds and moves, in order (see :class:`Segment`).
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    R: np.ndarray | None
    w: np.ndarray
    alpha: np.ndarray
    segments: tuple[Segment, ...] = field(default=())

    @property
    def dt(self) -> float:
        """Sampling period [s]."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else DT_DEFAULT

    @property
    def duration(self) -> float:
        """Last sample time [s]."""
        return float(self.t[-1])

    def __len__(self) -> int:
        return len(self.t)

    @property
    def moves(self) -> list[Segment]:
        """The move segments, in order."""
        return [s for s in self.segments if s.kind == "move"]

    @property
    def move_times(self) -> np.ndarray:
        """(M, 2) start and end time [s] of each move's motion (end = profile end, not tick)."""
        dt = self.dt
        return np.array([[m.k0 * dt, m.k0 * dt + m.profile.duration] for m in self.moves])

    @property
    def first_ramp_end(self) -> float:
        """Time [s] at which the first acceleration ramp ends (start-up transient window)."""
        m = self.moves[0]
        return m.k0 * self.dt + m.profile.ramp_time

    @property
    def stop_indices(self) -> np.ndarray:
        """Sample index at the end of the rest following each move (where a repeatability
        measurement is taken: the last sample before the next move, or the last sample)."""
        out = []
        segs = self.segments
        for i, s in enumerate(segs):
            if s.kind != "move":
                continue
            j = i + 1
            k = s.k1 - 1
            while j < len(segs) and segs[j].kind == "hold":
                k = segs[j].k1 - 1
                j += 1
            if j == len(segs):  # nothing follows: the final sample (at rest)
                k = len(self.t) - 1
            out.append(min(k, len(self.t) - 1))
        return np.array(out, dtype=int)


# ---------------------------------------------------------------------- building blocks
def _check_dt(dt) -> float:
    try:
        dt = float(dt)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(None, "dt", dt, "a positive sampling period in s") from None
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(None, "dt", dt, "a positive sampling period in s")
    return dt


def _nonneg(name, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(None, name, value, "a duration >= 0 in s") from None
    if not (math.isfinite(x) and x >= 0):
        raise ConfigError(None, name, value, "a duration >= 0 in s")
    return x


def check_duration(duration, dt: float, key: str = "duration", file=None) -> int:
    """Number of samples ``round(duration / dt) + 1`` of a run, or a ConfigError naming ``key``
    when it is not finite and positive or exceeds :data:`MAX_SAMPLES` (for callers that allocate
    per-tick arrays, e.g. the simulator's ``duration=``)."""
    try:
        d = float(duration)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(file, key, duration, "a duration >= 0 in s") from None
    if not (math.isfinite(d) and d >= 0):
        raise ConfigError(file, key, duration, "a finite duration >= 0 in s")
    m = d / dt
    if not m <= MAX_SAMPLES:
        raise ConfigError(file, key, duration,
                          f"a duration of at most MAX_SAMPLES x dt = {MAX_SAMPLES * dt:g} s "
                          f"({MAX_SAMPLES:.0e} samples of {dt:g} s)")
    return int(round(m)) + 1


def _ticks(duration: float, dt: float, what: str = "duration") -> int:
    """Whole ticks covering ``duration`` (rounded up, robust to float noise), at most
    :data:`MAX_SAMPLES`."""
    m = duration / dt
    if not m <= MAX_SAMPLES:
        raise ConfigError(None, what, duration,
                          f"a duration of at most MAX_SAMPLES x dt = {MAX_SAMPLES * dt:g} s "
                          f"({MAX_SAMPLES:.0e} samples of {dt:g} s); this asks for {duration:.3g} s")
    return int(math.ceil(m - 1e-9))


def _as_rot(R, name) -> np.ndarray | None:
    if R is None:
        return None
    R = np.asarray(R, dtype=float)
    if R.shape == (4, 4):
        R = R[:3, :3]
    if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-9) \
            or np.linalg.det(R) < 0:
        raise TrajectoryError(f"{name} must be a 3x3 rotation matrix")
    return R


class _Builder:
    """Accumulates segments then samples them in one go."""

    def __init__(self, dt: float, start: np.ndarray, R: np.ndarray | None):
        self.dt = dt
        self.pos = np.asarray(start, dtype=float)
        self.R = R
        self.items: list = []  # (kind, n_ticks, path, profile, R0, R1)

    def _add(self, n, what, duration):
        total = sum(it[1] for it in self.items) + n + 1
        if total > MAX_SAMPLES:
            raise ConfigError(None, what, duration,
                              f"a trajectory of at most MAX_SAMPLES = {MAX_SAMPLES:.0e} samples "
                              f"({MAX_SAMPLES * self.dt:g} s at dt = {self.dt:g} s); with this "
                              f"it would have {total} ({total * self.dt:.4g} s)")

    def hold(self, duration: float, what: str = "hold"):
        n = _ticks(duration, self.dt, what)
        self._add(n, what, duration)
        if n > 0:
            self.items.append(("hold", n, self.pos.copy(), None, self.R, self.R))

    def move(self, path: Path, profile: SpeedProfile, R1=None):
        gap = float(np.linalg.norm(path.start - self.pos))
        if gap > 1e-9:
            raise TrajectoryError(f"move starts {gap * 1e3:.6f} mm away from the previous end "
                                  f"point {self.pos * 1e3} mm")
        if R1 is not None and self.R is None:
            raise TrajectoryError("an orientation change needs the start orientation R0")
        R1 = self.R if R1 is None else R1
        n = _ticks(profile.duration, self.dt, "move duration")
        self._add(n, "move duration", profile.duration)
        self.items.append(("move", n, path, profile, self.R, R1))
        self.pos = path.end
        self.R = R1

    def build(self) -> CartesianTrajectory:
        dt = self.dt
        N = sum(it[1] for it in self.items) + 1  # + the final sample, at rest
        t = np.arange(N) * dt
        x = np.tile(self.pos, (N, 1))
        v = np.zeros((N, 3))
        a = np.zeros((N, 3))
        w = np.zeros((N, 3))
        al = np.zeros((N, 3))
        has_R = self.R is not None
        R = np.tile(self.R, (N, 1, 1)) if has_R else None
        segs = []
        k = 0
        for kind, n, path, prof, R0, R1 in self.items:
            sl = slice(k, k + n)
            if kind == "hold":
                x[sl] = path  # for a hold, the item carries the rest position
                if has_R:
                    R[sl] = R0
                segs.append(Segment("hold", k, k + n))
            else:
                s, sd, sdd, _ = prof.evaluate(t[sl] - t[k])
                x[sl], v[sl], a[sl] = path.kinematics(s, sd, sdd)
                if has_R:
                    phi = Rotation.from_matrix(R0.T @ R1).as_rotvec()
                    if np.linalg.norm(phi) > 0:
                        sig = (s / prof.length)[:, None]
                        R[sl] = R0 @ Rotation.from_rotvec(sig * phi).as_matrix()
                        axis_b = R0 @ phi / prof.length
                        w[sl] = sd[:, None] * axis_b
                        al[sl] = sdd[:, None] * axis_b
                    else:
                        R[sl] = R0
                segs.append(Segment("move", k, k + n, path, prof))
            k += n
        return CartesianTrajectory(t=t, x=x, v=v, a=a, R=R, w=w, alpha=al, segments=tuple(segs))


def _profile(length, speed, ramp_time, a_max, j_max, shape, dt=None) -> SpeedProfile:
    if ramp_time is None and a_max is None and j_max is None:
        ramp_time = PAPER_RAMP_TIME
    prof = SpeedProfile.plan(length, speed, ramp_time=ramp_time, a_max=a_max, j_max=j_max,
                             shape=shape)
    if dt is not None and prof.ramp_time < 2 * dt:
        key, val = ("ramp_time", ramp_time) if ramp_time is not None else \
            (("a_max", a_max) if a_max is not None else ("j_max", j_max))
        raise ConfigError(None, key, val,
                          f"a speed ramp of at least two samples (2 dt = {2 * dt:g} s; this gives "
                          f"{prof.ramp_time:.3g} s): a shorter ramp is not sampled, the speed "
                          "would jump from rest to cruise between two samples")
    return prof


# ---------------------------------------------------------------------- public builders
def path_trajectory(path: Path, speed: float, *, dt: float = DT_DEFAULT, R0=None, R1=None,
                    ramp_time: float | None = None, a_max: float | None = None,
                    j_max: float | None = None, shape: str = "quintic",
                    hold_before: float = 0.0, hold_after: float = 0.0) -> CartesianTrajectory:
    """One rest-to-rest move along ``path`` at cruise ``speed`` [m/s].

    Parameters
    ----------
    path : Path
    speed : float
        Cruise speed of the tool point [m/s] (lowered automatically if the path is too short).
    dt : float
        Sampling period [s].
    R0, R1 : (3, 3) or (4, 4), optional
        Start and end orientation; the orientation is interpolated about a fixed axis in
        proportion to the arc length. ``R0=None`` holds the start pose's orientation.
    ramp_time, a_max, j_max, shape
        See :meth:`SpeedProfile.plan`; default: ramp time :data:`PAPER_RAMP_TIME`.
    hold_before, hold_after : float
        Rest at the start and the end [s].
    """
    dt = _check_dt(dt)
    R0 = _as_rot(R0, "R0")
    R1 = _as_rot(R1, "R1")
    b = _Builder(dt, path.start, R0)
    if not isinstance(path, Path):
        raise ConfigError(None, "path", repr(path), "a Path (Line, Arc, Circle, PathSequence)")
    b.hold(_nonneg("hold_before", hold_before), "hold_before")
    prof = _profile(path.length, speed, ramp_time, a_max, j_max, shape, dt)
    if not prof.duration / dt <= MAX_SAMPLES:
        raise ConfigError(None, "speed", speed,
                          f"a speed at which the move fits in MAX_SAMPLES x dt = "
                          f"{MAX_SAMPLES * dt:g} s (it would take {prof.duration:.3g} s for "
                          f"{path.length * 1e3:.4g} mm)")
    b.move(path, prof, R1)
    b.hold(_nonneg("hold_after", hold_after), "hold_after")
    return b.build()


def line_trajectory(p0, p1, speed: float, **kwargs) -> CartesianTrajectory:
    """Rest-to-rest straight move from ``p0`` to ``p1`` [m]; see :func:`path_trajectory`."""
    return path_trajectory(Line(p0, p1), speed, **kwargs)


def arc_trajectory(p0, pm, p1, speed: float, **kwargs) -> CartesianTrajectory:
    """Rest-to-rest move on the arc from ``p0`` through ``pm`` to ``p1`` [m]."""
    return path_trajectory(Arc.through(p0, pm, p1), speed, **kwargs)


def circle_trajectory(A, B, C, w: float, *, cycles: int = 1, dwell: float = 0.5,
                      dt: float = DT_DEFAULT, R=None, ramp_time: float | None = None,
                      a_max: float | None = None, j_max: float | None = None,
                      shape: str = "quintic", hold_before: float = 0.0,
                      hold_after: float | None = None) -> CartesianTrajectory:
    """Full revolutions A -> B -> C -> A on the circle through three points.

    Parameters
    ----------
    A, B, C : (3,) m
        Points on the circle, in the order of travel; ``A`` is the start and stop point.
    w : float
        Angular speed about the centre at cruise [rad/s]; tool speed ``w * radius``.
    cycles : int
        Number of revolutions, each rest to rest, separated by ``dwell`` seconds at A.
    dwell : float
        Rest at A between cycles [s].
    dt : float
        Sampling period [s].
    R : (3, 3), optional
        Constant tool orientation (None: that of the start pose, filled in from FK at the seed).
    ramp_time, a_max, j_max, shape
        Speed ramp (see :meth:`SpeedProfile.plan`); default ramp time :data:`PAPER_RAMP_TIME`.
    hold_before : float
        Rest before the first cycle [s].
    hold_after : float, optional
        Rest after the last cycle [s] (default: ``dwell``).
    """
    try:
        w = float(w)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(None, "w", w, "an angular speed > 0 in rad/s") from None
    if not (math.isfinite(w) and w > 0):
        raise ConfigError(None, "w", w, "an angular speed > 0 in rad/s")
    if isinstance(cycles, bool) or not isinstance(cycles, (int, np.integer)) or cycles < 1:
        raise ConfigError(None, "cycles", cycles, "an integer >= 1")
    if cycles > MAX_SAMPLES:
        raise ConfigError(None, "cycles", cycles, f"a number of cycles whose run fits in "
                          f"MAX_SAMPLES = {MAX_SAMPLES:.0e} samples")
    dt = _check_dt(dt)
    circle = Circle.through(A, B, C)
    prof = _profile(circle.length, w * circle.radius, ramp_time, a_max, j_max, shape, dt)
    if prof.v_peak < w * circle.radius * (1 - 1e-9):
        # the profile lowers the speed of a path too short to reach it: for a straight move that
        # is a convenience, for the paper's experiment it would silently run another w
        w_max = prof.v_peak / circle.radius
        how = f"ramp_time = {prof.ramp_time:g} s" if ramp_time is not None or (
            a_max is None and j_max is None) else "these a_max/j_max"
        raise ConfigError(None, "w", w,
                          f"an angular speed the circle can reach with {how}: at most "
                          f"{w_max:.4g} rad/s (one revolution of {circle.length * 1e3:.4g} mm "
                          "is too short to ramp up to more and down again)")
    total = cycles * prof.duration
    if not total / dt <= MAX_SAMPLES:
        if prof.duration / dt <= MAX_SAMPLES / 2:
            raise ConfigError(None, "cycles", cycles,
                              f"a number of cycles whose run fits in MAX_SAMPLES x dt = "
                              f"{MAX_SAMPLES * dt:g} s: at most "
                              f"{int(MAX_SAMPLES * dt // prof.duration)} of {prof.duration:.4g} s")
        raise ConfigError(None, "w", w,
                          f"an angular speed whose run fits in MAX_SAMPLES x dt = "
                          f"{MAX_SAMPLES * dt:g} s: {cycles} cycle(s) at this w take {total:.3g} s "
                          f"(one revolution takes about 2 pi / w + the ramps)")
    b = _Builder(dt, circle.start, _as_rot(R, "R"))
    b.hold(_nonneg("hold_before", hold_before), "hold_before")
    for i in range(cycles):
        if i:
            b.hold(_nonneg("dwell", dwell), "dwell")
        b.move(circle, prof)
    b.hold(_nonneg("hold_after", dwell if hold_after is None else hold_after), "hold_after")
    return b.build()


def paper_circle(w: float, cycles: int = 1, **kwargs) -> CartesianTrajectory:
    """The paper's circle (Sec. 4): A, B, C of :data:`PAPER_A` etc., angular speed ``w``."""
    return circle_trajectory(PAPER_A, PAPER_B, PAPER_C, w, cycles=cycles, **kwargs)


def concatenate(trajs) -> CartesianTrajectory:
    """Join trajectories end to start (each ends at rest; the end point must match).

    The last sample of each piece is dropped (it equals the first of the next).
    """
    trajs = list(trajs)
    if not trajs:
        raise TrajectoryError("concatenate needs at least one trajectory")
    dt = trajs[0].dt
    for i in range(1, len(trajs)):
        if abs(trajs[i].dt - dt) > 1e-12:
            raise TrajectoryError(f"concatenate: trajectory {i} has dt = {trajs[i].dt}, not {dt}")
        gap = float(np.linalg.norm(trajs[i].x[0] - trajs[i - 1].x[-1]))
        if gap > 1e-9:
            raise TrajectoryError(f"concatenate: trajectory {i} starts {gap * 1e3:.6f} mm from "
                                  f"the end of trajectory {i - 1}")
    hasR = [tr.R is not None for tr in trajs]
    if any(hasR) and not all(hasR):
        raise TrajectoryError("concatenate: either all trajectories carry R or none")
    cut = [slice(0, len(tr) - 1) if i < len(trajs) - 1 else slice(0, len(tr))
           for i, tr in enumerate(trajs)]
    cat = lambda name: np.concatenate([getattr(tr, name)[c] for tr, c in zip(trajs, cut)])
    segs = []
    off = 0
    for tr, c in zip(trajs, cut):
        for s in tr.segments:
            segs.append(Segment(s.kind, s.k0 + off, s.k1 + off, s.path, s.profile))
        off += c.stop - c.start
    N = off
    return CartesianTrajectory(t=np.arange(N) * dt, x=cat("x"), v=cat("v"), a=cat("a"),
                               R=cat("R") if all(hasR) else None, w=cat("w"),
                               alpha=cat("alpha"), segments=tuple(segs))
