"""Inverse kinematics: closed form for PUMA-type arms (Craig, ch. 4), damped least squares otherwise.

PUMA-type means a modified-D-H table with twists ``alpha = (alpha0, -90, 0, -90, 90, -90)`` deg,
``a1 = a4 = a5 = 0`` and ``d5 = 0`` (``a0, alpha0, d1, d2, d3, d6`` arbitrary, ``a2, a3, d4`` the
arm). The JR605 of Table 1 is of this type. Its eight branches are
(shoulder left/right) x (elbow up/down) x (wrist flip / no flip).

Angles are in rad, lengths in m; error messages show positions in mm.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import KinematicsError
from .build import rot_x, rot_z

__all__ = ["make_ik_solver", "PumaIK", "NumericalIK", "is_puma_type"]

_TWO_PI = 2.0 * math.pi
_PUMA_ALPHA = (None, -math.pi / 2, 0.0, -math.pi / 2, math.pi / 2, -math.pi / 2)
_WRIST_SINGULAR = 1e-7     # |sin q5| below this: wrist singular
_SHOULDER_SINGULAR = 1e-7  # [m] wrist centre this close to axis 1: shoulder singular
_REACH_TOL = 1e-9          # [m] tolerance at the workspace boundary


def _pose_str(T) -> str:
    p = np.asarray(T)[:3, 3] * 1e3
    return f"pose at ({p[0]:.1f}, {p[1]:.1f}, {p[2]:.1f}) mm"


def _check_T(T):
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise KinematicsError(f"target must be a finite (4, 4) homogeneous transform, got shape "
                              f"{T.shape}")
    R = T[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise KinematicsError(f"{_pose_str(T)}: the rotation part is not a rotation matrix")
    return T


def is_puma_type(kin) -> bool:
    """True when the D-H table has the PUMA 560 structure (see module docstring)."""
    if kin is None or kin.convention != "mdh" or len(kin.joints) != 6:
        return False
    j = kin.joints
    for k in range(1, 6):
        if abs(j[k].alpha - _PUMA_ALPHA[k]) > 1e-12:
            return False
    return (abs(j[1].a) < 1e-12 and abs(j[4].a) < 1e-12 and abs(j[5].a) < 1e-12
            and abs(j[4].d) < 1e-12 and abs(j[2].a) > 1e-9)


class _Limits:
    """Shared joint-limit handling: pick 2 pi representatives inside the limits."""

    def __init__(self, robot):
        self.q_min = np.array(robot.q_min)
        self.q_max = np.array(robot.q_max)
        self.tol = 1e-9

    def place(self, theta, ref):
        """Shift each angle by multiples of 2 pi to lie in the limits, nearest ``ref``.

        Returns ``(q, bad)``: ``bad`` is the index of the first joint that cannot be placed or -1.
        """
        q, bad = self.place_many(np.asarray(theta)[None, :], ref)
        return q[0], int(bad[0])

    _K = np.arange(-2, 3, dtype=float)

    def place_many(self, theta, ref):
        """Vectorised :meth:`place` over ``(m, n)`` angles; returns ``(q (m, n), bad (m,))``."""
        theta = np.asarray(theta, dtype=float)
        ref = np.asarray(ref, dtype=float)
        k = np.round((ref - theta) / _TWO_PI)
        c = theta[..., None] + (k[..., None] + self._K) * _TWO_PI          # (m, n, 5)
        ok = (c >= (self.q_min - self.tol)[:, None]) & (c <= (self.q_max + self.tol)[:, None])
        dist = np.where(ok, np.abs(c - ref[:, None]), np.inf)
        idx = np.argmin(dist, axis=-1)
        q = np.take_along_axis(c, idx[..., None], axis=-1)[..., 0]
        q = np.clip(q, self.q_min, self.q_max)
        valid = np.any(ok, axis=-1)                                           # (m, n)
        bad = np.where(valid.all(axis=1), -1, np.argmin(valid, axis=1))
        return q, bad


class PumaIK:
    """Closed-form IK of a PUMA-type arm (Craig, *Introduction to Robotics*, Sec. 4.7).

    Parameters
    ----------
    robot : Robot
        A robot whose ``kinematics`` passes :func:`is_puma_type`.
    """

    def __init__(self, robot):
        kin = robot.kinematics
        j = kin.joints
        self.robot = robot
        self.limits = _Limits(robot)
        self.offset = np.array([r.theta_offset for r in j])
        self.a2, self.a3 = j[2].a, j[3].a
        self.d3 = j[1].d + j[2].d      # z2 and z3 are parallel: the offsets add up
        self.d4 = j[3].d
        pre = np.eye(4)                 # Rx(alpha0) Tx(a0) Tz(d1): constant part of joint 1
        pre[:3, :3] = rot_x(j[0].alpha)
        pre[:3, 3] = rot_x(j[0].alpha) @ np.array([j[0].a, 0.0, j[0].d])
        self.left = np.linalg.inv(np.asarray(kin.base) @ pre)
        post = np.eye(4)
        post[2, 3] = j[5].d             # Tz(d6) commutes with Rz(q6)
        self.right = np.linalg.inv(post @ np.asarray(kin.tool))
        self.reach_max = abs(self.a2) + math.hypot(self.a3, self.d4)
        self.reach_min = abs(abs(self.a2) - math.hypot(self.a3, self.d4))

    # -- raw solutions in D-H angles theta (no limits)
    def _solve(self, T):
        W = self.left @ T @ self.right
        px, py, pz = W[:3, 3]
        R = W[:3, :3]
        a2, a3, d3, d4 = self.a2, self.a3, self.d3, self.d4
        rho2 = px * px + py * py
        r = math.sqrt(max(px * px + py * py + pz * pz - d3 * d3, 0.0))
        K = (px * px + py * py + pz * pz - a2 * a2 - a3 * a3 - d3 * d3 - d4 * d4) / (2.0 * a2)
        disc3 = a3 * a3 + d4 * d4 - K * K
        if disc3 < -_REACH_TOL or rho2 - d3 * d3 < -_REACH_TOL:
            if r > self.reach_max:
                why = f"out of reach by {(r - self.reach_max) * 1e3:.1f} mm (wrist centre " \
                      f"{r * 1e3:.1f} mm from the shoulder, maximum {self.reach_max * 1e3:.1f} mm)"
            elif r < self.reach_min:
                why = f"too close to the shoulder by {(self.reach_min - r) * 1e3:.1f} mm " \
                      f"(minimum {self.reach_min * 1e3:.1f} mm)"
            else:
                why = "wrist centre inside the shoulder-offset cylinder (out of reach)"
            raise KinematicsError(f"{_pose_str(T)}: {why}")
        if rho2 - d3 * d3 < _SHOULDER_SINGULAR**2:
            raise KinematicsError(f"{_pose_str(T)}: shoulder singular (wrist centre on axis 1)")
        s1r = math.sqrt(max(rho2 - d3 * d3, 0.0))
        s3r = math.sqrt(max(disc3, 0.0))
        out = []
        for sh in (1.0, -1.0):
            t1 = math.atan2(py, px) - math.atan2(d3, sh * s1r)
            c1, s1 = math.cos(t1), math.sin(t1)
            u = c1 * px + s1 * py
            for el in (1.0, -1.0):
                t3 = math.atan2(a3, d4) - math.atan2(K, el * s3r)
                c3, s3 = math.cos(t3), math.sin(t3)
                s23 = (-a3 - a2 * c3) * pz + u * (a2 * s3 - d4)
                c23 = (a2 * s3 - d4) * pz + (a3 + a2 * c3) * u
                t23 = math.atan2(s23, c23)
                t2 = t23 - t3
                R03 = rot_z(t1) @ rot_x(-math.pi / 2) @ rot_z(t2) @ rot_z(t3)
                Wr = R03.T @ R @ rot_x(math.pi / 2)   # = Ry(t4) Rz(t5) Ry(t6)
                sb = math.hypot(Wr[1, 0], Wr[1, 2])
                if sb < _WRIST_SINGULAR:
                    raise KinematicsError(f"{_pose_str(T)}: wrist singular (q5 = 0: axes 4 and 6 "
                                          "aligned)")
                t5 = math.atan2(sb, Wr[1, 1])
                t4 = math.atan2(Wr[2, 1], -Wr[0, 1])
                t6 = math.atan2(Wr[1, 2], Wr[1, 0])
                out.append(np.array([t1, t2, t3, t4, t5, t6]))
                out.append(np.array([t1, t2, t3, t4 + math.pi, -t5, t6 + math.pi]))
        return out

    def _branches(self, T):
        T = _check_T(T)
        return T, [th - self.offset for th in self._solve(T)]

    def ik_all(self, T):
        """All solutions within the joint limits (each angle placed nearest 0)."""
        T, raw = self._branches(T)
        Q, bad = self.limits.place_many(np.array(raw), np.zeros(6))
        sols = [Q[i] for i in range(len(raw)) if bad[i] < 0]
        if not sols:
            bad, q = int(bad[0]), raw[0]
            raise KinematicsError(f"{_pose_str(T)}: joint {bad + 1} limit: every solution "
                                  f"violates a joint limit (e.g. q{bad + 1} = "
                                  f"{math.degrees(q[bad]):.1f} deg)")
        return sols

    def ik(self, T, seed):
        """The valid solution nearest ``seed`` (each angle placed nearest its seed)."""
        T, raw = self._branches(T)
        Q, bad = self.limits.place_many(np.array(raw), seed)
        d = np.where(bad < 0, np.sum((Q - seed) ** 2, axis=1), np.inf)
        i = int(np.argmin(d))
        best = Q[i].copy() if np.isfinite(d[i]) else None
        if best is None:
            bad, q = int(bad[0]), raw[0]
            raise KinematicsError(f"{_pose_str(T)}: joint {bad + 1} limit: every solution "
                                  f"violates a joint limit (e.g. q{bad + 1} = "
                                  f"{math.degrees(q[bad]):.1f} deg)")
        return best


class NumericalIK:
    """Damped-least-squares IK on the Pinocchio model (any serial arm).

    Parameters
    ----------
    robot : Robot
    tol : float
        Convergence threshold on ``|log6(T_cur^-1 T)|`` [m, rad].
    max_iter : int
        Iterations per start.
    damping : float
        DLS damping ``lambda``.
    """

    def __init__(self, robot, tol=1e-10, max_iter=200, damping=1e-3, restarts=24):
        self.robot = robot
        self.model = pin.Model(robot.model)
        self.data = self.model.createData()
        self.fid = robot.tool_frame_id
        self.limits = _Limits(robot)
        self.tol, self.max_iter, self.damping = tol, max_iter, damping
        self.restarts = restarts

    def solve_from(self, T, q0):
        """Newton/DLS from ``q0``; returns ``(q, error_norm)``."""
        M_target = pin.SE3(T)
        q = np.array(q0, dtype=float)
        n = q.shape[0]
        err_n = math.inf
        for _ in range(self.max_iter):
            pin.forwardKinematics(self.model, self.data, q)
            cur = pin.updateFramePlacement(self.model, self.data, self.fid)
            e = pin.log6(cur.actInv(M_target)).vector
            err_n = float(np.linalg.norm(e))
            if err_n < self.tol:
                break
            J = pin.computeFrameJacobian(self.model, self.data, q, self.fid,
                                         pin.ReferenceFrame.LOCAL)
            lam2 = self.damping**2 if err_n > 1e-6 else 0.0
            dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), e) if n >= 6 else \
                np.linalg.solve(J.T @ J + lam2 * np.eye(n), J.T @ e)
            step = np.linalg.norm(dq)
            if step > 0.5:
                dq *= 0.5 / step
            q += dq
        return q, err_n

    def _starts(self, seed):
        rng = np.random.default_rng(12345)
        lo = np.maximum(self.limits.q_min, -math.pi)
        hi = np.minimum(self.limits.q_max, math.pi)
        yield np.asarray(seed, dtype=float)
        yield np.array(self.robot.q_home)
        for _ in range(self.restarts):
            yield rng.uniform(lo, hi)

    def _fail(self, T, err):
        raise KinematicsError(f"{_pose_str(T)}: no solution found (residual {err:.3g}); "
                              "out of reach, singular, or outside the joint limits")

    def ik(self, T, seed):
        T = _check_T(T)
        best_err, bad = math.inf, None
        for q0 in self._starts(seed):
            q, err = self.solve_from(T, q0)
            if err < 1e-8:
                qq, b = self.limits.place(q, seed)
                if b < 0:
                    return qq
                bad = b
            best_err = min(best_err, err)
        if bad is not None:
            raise KinematicsError(f"{_pose_str(T)}: joint {bad + 1} limit: the solutions found "
                                  "violate a joint limit")
        self._fail(T, best_err)

    def ik_all(self, T):
        T = _check_T(T)
        sols, best_err = [], math.inf
        for q0 in self._starts(self.robot.q_home):
            q, err = self.solve_from(T, q0)
            best_err = min(best_err, err)
            if err < 1e-8:
                qq, b = self.limits.place(q, np.zeros_like(q))
                if b < 0 and all(np.abs(np.angle(np.exp(1j * (qq - s)))).max() > 1e-6
                                 for s in sols):
                    sols.append(qq)
        if not sols:
            self._fail(T, best_err)
        return sols


def make_ik_solver(robot):
    """Closed-form solver for PUMA-type D-H robots, damped least squares otherwise."""
    if is_puma_type(robot.kinematics):
        return PumaIK(robot)
    return NumericalIK(robot)
