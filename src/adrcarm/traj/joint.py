"""Joint references: Cartesian trajectories through IK, and joint-space waypoint moves.

:func:`joint_reference` solves the inverse kinematics on *knots* (every ``knot_every`` samples
of each move, by default every 2 ms, plus the ticks on either side of every breakpoint of the speed profile and every
segment boundary; rests are constant) and fills the samples in between with the quintic Hermite
interpolant of ``(q, qd, qdd)`` at the knots. At a knot, ``qd = J^-1 [v; w]`` and
``qdd = J^-1 ([a; alpha] - Jdot qd)`` exactly; between knots ``qd`` and ``qdd`` are the exact
derivatives of the interpolated ``q`` (so the three arrays are mutually consistent), and the
interpolation error is of order ``h^6 q^(6)`` (about 1e-13 m at the tool for the paper's circle
with ``h`` = 2 ms; see ``info["interp_check_m"]``). ``knot_every=1`` solves the IK at every sample.

Identical repeated moves (same path, profile and orientation from the same joint state, e.g. the
cycles of the repeatability experiment) are solved once and copied.

Before returning, the reference is checked and refused with a :class:`TrajectoryError` naming the
time and the tool point (mm) if the IK fails (out of the workspace), the scaled Jacobian's
condition number exceeds ``cond_max`` (singularity), a joint position or speed limit is exceeded,
or the IK jumps to another branch between knots.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError, KinematicsError, TrajectoryError
from .profiles import SpeedProfile
from .reference import JointReference, _finite
from .trajectory import DT_DEFAULT, MAX_SAMPLES, CartesianTrajectory

#: Default bound on the condition number of the scaled Jacobian ``diag(1/L, 1/L, 1/L, 1, 1, 1) J``
#: with ``L = 0.3 m`` (on the JR605 about 6 / |q5| near the wrist singularity: 100 ~ |q5| < 3.5 deg).
COND_MAX = 100.0
LENGTH_SCALE = 0.3
#: Default IK knot spacing [s].
KNOT_DT = 2e-3


def _where(t: float, x) -> str:
    x = np.asarray(x, dtype=float) * 1e3
    return f"t = {t:.6f} s, tool point ({x[0]:.3f}, {x[1]:.3f}, {x[2]:.3f}) mm"


def _hermite_coeffs(h, p0, v0, a0, p1, v1, a1):
    """Coefficients c0..c5 (in the normalised time tau in [0, 1]) of the quintic Hermite."""
    P = p1 - p0 - v0 * h - 0.5 * a0 * h**2
    V = (v1 - v0 - a0 * h) * h
    A = (a1 - a0) * h**2
    return (p0, v0 * h, 0.5 * a0 * h**2, 10 * P - 4 * V + 0.5 * A, -15 * P + 7 * V - A,
            6 * P - 3 * V + 0.5 * A)


def _interpolate(knots: np.ndarray, dt: float, Q, QD, QDD, q, qd, qdd):
    """Fill q, qd, qdd (N, n) between the knot samples (sorted indices) in place."""
    k0, k1 = knots[:-1], knots[1:]
    counts = k1 - k0
    idx = np.repeat(np.arange(len(k0)), counts)           # interval of each inner sample
    k = np.arange(knots[0], knots[-1])
    tau = ((k - k0[idx]) / counts[idx])[:, None]
    h = (counts * dt)[:, None]
    c = _hermite_coeffs(h, Q[:-1], QD[:-1], QDD[:-1], Q[1:], QD[1:], QDD[1:])
    c = [ci[idx] for ci in c]
    hh = h[idx]
    q[k] = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))))
    qd[k] = (c[1] + tau * (2 * c[2] + tau * (3 * c[3] + tau * (4 * c[4] + tau * 5 * c[5])))) / hh
    qdd[k] = (2 * c[2] + tau * (6 * c[3] + tau * (12 * c[4] + tau * 20 * c[5]))) / hh**2
    q[knots[-1]], qd[knots[-1]], qdd[knots[-1]] = Q[-1], QD[-1], QDD[-1]


def _move_knots(k0: int, k1: int, dt: float, profile: SpeedProfile, every: int) -> np.ndarray:
    """Local knot indices (0 .. k1-k0) of a move: a regular grid plus ticks around breakpoints."""
    n = k1 - k0
    ks = set(range(0, n + 1, every)) | {n}
    for b in profile.breakpoints:
        f = b / dt
        for kk in (math.floor(f + 1e-9), math.ceil(f - 1e-9)):
            if 0 <= kk <= n:
                ks.add(int(kk))
    return np.array(sorted(ks), dtype=int)


def joint_reference(robot, traj: CartesianTrajectory, seed=None, *,
                    knot_every: int | None = None, knot_dt: float = KNOT_DT,
                    cond_max: float = COND_MAX, length_scale: float = LENGTH_SCALE,
                    jump_tol: float = 1e-3, limit_margin: float = 0.0,
                    speed_margin: float = 1.0, use_newton: bool = True) -> JointReference:
    """Joint reference of a Cartesian trajectory through the robot's IK.

    Parameters
    ----------
    robot : Robot
        Needs ``fk``, ``ik(T, seed)``, ``jacobian``, ``jacobian_dot_qd``, ``q_min``, ``q_max``,
        ``qd_max``, ``q_home``.
    traj : CartesianTrajectory
        Tool-point trajectory (``traj.R = None``: hold the orientation of the seed pose).
    seed : (n,) rad, optional
        Joint configuration to start from (default ``robot.q_home``); the first IK solution is
        the one nearest to it, and each later one is seeded by the previous knot.
    knot_every : int, optional
        IK knot spacing in samples (1 = every sample); default ``round(knot_dt / dt)``, >= 1.
    knot_dt : float
        Knot spacing [s] used when ``knot_every`` is not given (default 2 ms).
    cond_max : float
        Largest accepted condition number of ``diag(1/L, 1/L, 1/L, 1, 1, 1) J``.
    length_scale : float
        ``L`` [m] of that scaling.
    jump_tol : float
        Largest accepted deviation [rad] of the increment between two knots from the one
        predicted by their derivatives (a larger one means a jump to another IK branch).
    limit_margin : float
        Required distance [rad] from the joint position limits.
    speed_margin : float
        Fraction of ``robot.qd_max`` allowed (1 = the limit itself).
    use_newton : bool
        Solve each knot by Newton iterations on the pose (FK + Jacobian, to 1e-14 m and rad)
        from the Taylor prediction of the previous knot, falling back to ``robot.ik`` (seeded
        by the previous knot) when they do not converge; much faster than a closed-form IK call
        and on the same branch by continuity. ``False``: ``robot.ik`` at every knot.

    Returns
    -------
    JointReference
        With ``x = traj.x`` and ``R`` (``traj.R`` or the held seed orientation), and ``info``:
        ``knots`` (number of knots solved), ``ik_calls`` (calls of ``robot.ik``), ``cond_max`` (largest condition number met),
        ``interp_check_m`` (largest tool-point error of FK at interval midpoints checked).

    Raises
    ------
    TrajectoryError
        Out of the workspace, near a singularity, outside joint limits, or an IK branch jump; the
        message names the time and the tool point in mm.
    ConfigError
        Bad parameters.
    """
    if not isinstance(traj, CartesianTrajectory):
        raise ConfigError(None, "traj", repr(traj) if not isinstance(traj, str) else traj,
                          "a CartesianTrajectory, e.g. paper_circle(2.0) or "
                          "line_trajectory(p0, p1, speed)")
    if not all(hasattr(robot, a) for a in ("n", "fk", "ik", "jacobian", "jacobian_dot_qd",
                                              "q_min", "q_max", "qd_max", "q_home")):
        raise ConfigError(None, "robot", repr(robot) if not isinstance(robot, str) else robot,
                          "a Robot, e.g. adrcarm.load_robot('jr605')")
    if not (isinstance(knot_dt, (int, float)) and _finite(knot_dt) and knot_dt > 0):
        raise ConfigError(None, "knot_dt", knot_dt, "a positive knot spacing in s")
    if knot_every is None:
        knot_every = max(1, int(round(knot_dt / traj.dt)))
    if not isinstance(knot_every, (int, np.integer)) or knot_every < 1:
        raise ConfigError(None, "knot_every", knot_every, "an integer >= 1")
    for name, val in (("cond_max", cond_max), ("length_scale", length_scale),
                      ("jump_tol", jump_tol), ("speed_margin", speed_margin)):
        if isinstance(val, bool) or not (isinstance(val, (int, float)) and _finite(val)
                                         and val > 0):
            raise ConfigError(None, name, val, "a positive number")
    if isinstance(limit_margin, bool) or not (isinstance(limit_margin, (int, float))
                                              and _finite(limit_margin) and limit_margin >= 0):
        raise ConfigError(None, "limit_margin", limit_margin, "a margin >= 0 in rad")
    n = robot.n
    try:
        seed = np.array(robot.q_home if seed is None else seed, dtype=float).reshape(n)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(None, "seed", seed, f"{n} joint angles in rad") from None
    if not np.all(np.isfinite(seed)):
        raise ConfigError(None, "seed", seed.tolist(), f"{n} finite joint angles in rad")
    N, dt = len(traj), traj.dt
    if traj.R is None:
        R = np.broadcast_to(robot.fk(seed)[:3, :3], (N, 3, 3)).copy()
    else:
        R = traj.R
    xdd = np.hstack([traj.v, traj.w])
    add = np.hstack([traj.a, traj.alpha])
    scale = np.array([1 / length_scale] * 3 + [1.0] * 3)[:, None]
    _check_segments(traj)
    vmax = np.asarray(robot.qd_max, dtype=float) * speed_margin
    q = np.empty((N, n))
    qd = np.empty((N, n))
    qdd = np.empty((N, n))
    stats = {"knots": 0, "ik_calls": 0, "cond_max": 0.0, "interp_check_m": 0.0}

    def target(k):
        T = np.eye(4)
        T[:3, :3] = R[k]
        T[:3, 3] = traj.x[k]
        return T

    def newton(k, q0):
        """Newton iterations on the pose from a close prediction; None if not converged."""
        qk = q0.copy()
        for _ in range(6):
            Tk = robot.fk(qk)
            E = R[k] @ Tk[:3, :3].T
            err = np.concatenate([traj.x[k] - Tk[:3, 3],
                                  0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0],
                                                  E[1, 0] - E[0, 1]])])
            if np.max(np.abs(err)) < 1e-14:
                return qk
            try:
                qk = qk + _task_solve(robot.jacobian(qk), err)
            except np.linalg.LinAlgError:
                return None
        return None

    def solve(k, prev, pred=None):
        qk = newton(k, pred) if pred is not None else None
        if qk is None:
            stats["ik_calls"] += 1
            try:
                qk = np.asarray(robot.ik(target(k), prev), dtype=float)
            except KinematicsError as e:
                raise TrajectoryError(f"{_where(traj.t[k], traj.x[k])}: out of the workspace or "
                                      f"unreachable (IK: {e})") from None
        J = robot.jacobian(qk)
        c = float(np.linalg.cond(scale * J))
        stats["knots"] += 1
        stats["cond_max"] = max(stats["cond_max"], c)
        if not c <= cond_max:
            raise TrajectoryError(f"{_where(traj.t[k], traj.x[k])}: too close to a singularity "
                                  f"(condition number {c:.3g} > cond_max = {cond_max:g}, "
                                  f"q = {np.round(qk, 4).tolist()} rad)")
        qdk = _task_solve(J, xdd[k])
        over = np.abs(qdk) > vmax
        if np.any(over):
            j = int(np.argmax(over))
            raise TrajectoryError(f"{_where(traj.t[k], traj.x[k])}: joint {j + 1} speed "
                                  f"{qdk[j]:.4g} rad/s exceeds its limit {vmax[j]:.4g} rad/s "
                                  f"(qd_max x speed_margin); slow the trajectory down")
        qddk = _task_solve(J, add[k] - robot.jacobian_dot_qd(qk, qdk))
        return qk, qdk, qddk

    def check_jump(k, kprev, qk, qdk, qddk, qprev, qdprev, qddprev):
        # increment predicted by both ends' derivatives (Hermite/Euler-Maclaurin, error O(h^5))
        h = (k - kprev) * dt
        pred = qprev + 0.5 * h * (qdprev + qdk) + h**2 / 12.0 * (qddprev - qddk)
        dev = np.abs(qk - pred)
        j = int(np.argmax(dev))
        if dev[j] > jump_tol:
            raise TrajectoryError(f"{_where(traj.t[k], traj.x[k])}: IK branch jump on joint "
                                  f"{j + 1} ({qprev[j]:.4f} -> {qk[j]:.4f} rad over {h:.4g} s)")

    # state at sample 0
    q[0], qd[0], qdd[0] = solve(0, seed)
    cache: dict = {}
    for seg in traj.segments:
        a, b = seg.k0, seg.k1                       # samples a .. b (b = start of next segment)
        b = min(b, N - 1)
        if b <= a:
            continue
        if seg.kind == "hold":
            # rest: the same pose, the same joints (the previous sample is at rest too)
            q[a:b + 1] = q[a]
            qd[a:b + 1] = 0.0
            qdd[a:b + 1] = 0.0
            continue
        key = (id(seg.path), seg.profile, b - a, R[a].tobytes(), R[b].tobytes())
        hit = cache.get(key)
        if hit is not None and np.allclose(hit[0][0], q[a], atol=1e-12, rtol=0):
            q[a:b + 1], qd[a:b + 1], qdd[a:b + 1] = hit
            continue
        loc = _move_knots(a, b, dt, seg.profile, int(knot_every))
        K = loc + a
        QK = np.empty((len(K), n))
        QDK = np.empty_like(QK)
        QDDK = np.empty_like(QK)
        QK[0], QDK[0], QDDK[0] = q[a], qd[a], qdd[a]
        for i in range(1, len(K)):
            h = (K[i] - K[i - 1]) * dt
            pred = QK[i - 1] + QDK[i - 1] * h + 0.5 * QDDK[i - 1] * h**2
            s = solve(K[i], QK[i - 1], pred if use_newton else None)
            check_jump(K[i], K[i - 1], *s, QK[i - 1], QDK[i - 1], QDDK[i - 1])
            QK[i], QDK[i], QDDK[i] = s
        _interpolate(K, dt, QK, QDK, QDDK, q, qd, qdd)
        # spot-check the interpolation at a few interval midpoints
        gaps = np.nonzero(np.diff(K) > 1)[0]
        for g in gaps[:: max(1, len(gaps) // 8)]:
            m = (K[g] + K[g + 1]) // 2
            err = float(np.linalg.norm(robot.fk(q[m])[:3, 3] - traj.x[m]))
            stats["interp_check_m"] = max(stats["interp_check_m"], err)
        cache[key] = (q[a:b + 1].copy(), qd[a:b + 1].copy(), qdd[a:b + 1].copy())
    _check_limits(robot, traj, q, qd, limit_margin, speed_margin)
    return JointReference(t=traj.t.copy(), q=q, qd=qd, qdd=qdd, x=traj.x.copy(), R=R,
                          info=stats)


def _task_solve(J, b):
    """Joint rates of the tool rates ``b`` (6,): ``J^-1 b`` for a 6-joint arm; for a redundant arm
    (n > 6) the minimum-norm ``J^+ b`` (the pseudo-inverse), which leaves the self-motion at rest."""
    if J.shape[0] == J.shape[1]:
        return np.linalg.solve(J, b)
    return np.linalg.lstsq(J, b, rcond=None)[0]


def _check_segments(traj) -> None:
    """The segments must cover every sample, in order: they decide what is solved (a segment
    ``[k0, k1)`` also fixes sample ``k1``, the start of the next one or the final rest)."""
    k = 0
    for seg in traj.segments:
        if seg.k0 != k or seg.k1 <= seg.k0:
            break
        k = seg.k1
    last = len(traj.t) - 1
    if k < last:
        raise TrajectoryError(f"the trajectory's segments cover samples 0..{k} of 0..{last}: "
                              f"build it with circle_trajectory, path_trajectory or concatenate, whose "
                              f"holds and moves cover every sample")


def _check_limits(robot, traj, q, qd, margin, speed_margin):
    lo = np.asarray(robot.q_min, dtype=float) + margin
    hi = np.asarray(robot.q_max, dtype=float) - margin
    bad = (q < lo) | (q > hi)
    if np.any(bad):
        k, j = np.argwhere(bad)[0]
        raise TrajectoryError(f"{_where(traj.t[k], traj.x[k])}: joint {j + 1} at "
                              f"{q[k, j]:.6f} rad leaves its limits [{lo[j]:.6f}, {hi[j]:.6f}] rad"
                              + (f" (margin {margin:g} rad)" if margin else ""))
    vmax = np.asarray(robot.qd_max, dtype=float) * speed_margin
    bad = np.abs(qd) > vmax
    if np.any(bad):
        k, j = np.argwhere(bad)[0]
        raise TrajectoryError(f"{_where(traj.t[k], traj.x[k])}: joint {j + 1} speed "
                              f"{qd[k, j]:.4f} rad/s exceeds its limit {vmax[j]:.4f} rad/s "
                              f"(qd_max x speed_margin); slow the trajectory down")


# ---------------------------------------------------------------------- joint-space moves
def joint_waypoints(waypoints, durations, *, dt: float = DT_DEFAULT, kind: str = "quintic",
                    ramp_fraction: float = 0.25, hold_before: float = 0.0,
                    hold_after: float = 0.0, robot=None) -> JointReference:
    """Rest-to-rest joint-space moves through waypoints.

    Parameters
    ----------
    waypoints : (M, n) rad
        Joint configurations, M >= 2; the reference stops at each.
    durations : float or (M-1,) s
        Duration of each move (rounded up to whole ticks).
    dt : float
        Sampling period [s].
    kind : {"quintic", "trapezoid"}
        ``"quintic"``: ``q0 + (q1 - q0) (10 u^3 - 15 u^4 + 6 u^5)``; ``"trapezoid"``: a
        speed trapezoid with smoothstep (quintic) ramps of ``ramp_fraction`` of the move each
        (see :class:`SpeedProfile`).
    ramp_fraction : float
        In (0, 0.5], for ``"trapezoid"``.
    hold_before, hold_after : float
        Rest [s] at the first and last waypoint.
    robot : Robot, optional
        If given, the reference is checked against its joint position and speed limits
        (:class:`TrajectoryError`), and ``x``/``R`` are filled from FK.

    Returns
    -------
    JointReference
    """
    W = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if W.ndim != 2 or len(W) < 2 or not np.all(np.isfinite(W)):
        raise ConfigError(None, "waypoints", waypoints, "an (M >= 2, n) array of finite rad")
    try:
        D = np.broadcast_to(np.asarray(durations, dtype=float), (len(W) - 1,))
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(None, "durations", durations, "positive durations in s, one per "
                          "move") from None
    if not np.all(np.isfinite(D)) or np.any(D <= 0):
        raise ConfigError(None, "durations", durations, "positive durations in s, one per move")
    if kind not in ("quintic", "trapezoid"):
        raise ConfigError(None, "kind", kind, "'quintic' or 'trapezoid'")
    if kind == "trapezoid" and not (0 < ramp_fraction <= 0.5):
        raise ConfigError(None, "ramp_fraction", ramp_fraction, "a number in (0, 0.5]")
    if not (isinstance(dt, (int, float)) and dt > 0 and _finite(dt)):
        raise ConfigError(None, "dt", dt, "a positive sampling period in s")
    for name, v in (("hold_before", hold_before), ("hold_after", hold_after)):
        if not (isinstance(v, (int, float)) and _finite(v) and v >= 0):
            raise ConfigError(None, name, v, "a duration >= 0 in s")
    total = (float(np.sum(D)) + hold_before + hold_after) / dt
    if total > MAX_SAMPLES:
        raise ConfigError(None, "durations", durations,
                          f"moves and holds of at most MAX_SAMPLES x dt = {MAX_SAMPLES * dt:g} s "
                          f"in all (these take {total * dt:.3g} s)")
    if robot is not None and W.shape[1] != robot.n:
        raise ConfigError(None, "waypoints", f"shape {W.shape}", f"(M, {robot.n}) for robot "
                          f"{robot.name}")
    pieces_q, pieces_qd, pieces_qdd = [], [], []

    def rest(qv, duration):
        m = int(math.ceil(duration / dt - 1e-9))
        if m > 0:
            pieces_q.append(np.tile(qv, (m, 1)))
            pieces_qd.append(np.zeros((m, len(qv))))
            pieces_qdd.append(np.zeros((m, len(qv))))

    rest(W[0], hold_before)
    for i, T in enumerate(D):
        m = int(math.ceil(T / dt - 1e-9))
        tl = np.arange(m) * dt
        if kind == "quintic":
            u = np.clip(tl / T, 0, 1)
            s = u**3 * (10 - 15 * u + 6 * u**2)
            sd = 30 * u**2 * (1 - u) ** 2 / T
            sdd = 60 * u * (1 - u) * (1 - 2 * u) / T**2
        else:
            Ta = ramp_fraction * T
            prof = SpeedProfile.plan(1.0, 1.0 / (T - Ta), ramp_time=Ta)
            s, sd, sdd, _ = prof.evaluate(tl)
        dq = W[i + 1] - W[i]
        pieces_q.append(W[i] + s[:, None] * dq)
        pieces_qd.append(sd[:, None] * dq)
        pieces_qdd.append(sdd[:, None] * dq)
    rest(W[-1], hold_after)
    q = np.vstack(pieces_q + [W[-1][None]])
    qd = np.vstack(pieces_qd + [np.zeros((1, W.shape[1]))])
    qdd = np.vstack(pieces_qdd + [np.zeros((1, W.shape[1]))])
    t = np.arange(len(q)) * dt
    x = R = None
    if robot is not None:
        Ts = [robot.fk(qk) for qk in q]
        x = np.array([T[:3, 3] for T in Ts])
        R = np.array([T[:3, :3] for T in Ts])
        _check_limits(robot, _Stub(t, x), q, qd, 0.0, 1.0)
    return JointReference(t=t, q=q, qd=qd, qdd=qdd, x=x, R=R)


class _Stub:
    def __init__(self, t, x):
        self.t, self.x = t, x
