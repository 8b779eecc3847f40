"""Compiled rigid-body dynamics of a Pinocchio kinematic tree: RNEA, CRBA and ABA.

Pinocchio's Python API cannot be called from numba-compiled code, so the three algorithms the
plant needs inside a compiled loop are written here once, in Featherstone's spatial-vector
formulation as Pinocchio implements them (R. Featherstone, *Rigid Body Dynamics Algorithms*,
Springer 2008: RNEA Table 5.1, CRBA Table 6.2, ABA Table 7.1), on arrays read from the Pinocchio
model. Pinocchio stays the source of every robot (:func:`chain_from_model` reads
``model.parents``, ``model.jointPlacements``, the joint axes, ``model.inertias`` and
``model.gravity``) and the reference: ``tests/robot/test_rbd.py`` checks every function against
``pin.rnea`` / ``pin.crba`` / ``pin.aba``.

Conventions are Pinocchio's: spatial motion ``(v, w)`` and force ``(f, n)``, linear part first,
every body's quantities in its own joint frame; ``liMi = jointPlacement * X_J(q)`` is the pose of
joint ``i``'s frame in its parent's. One 6x6 matrix ``X[k]`` per body, the *force* transform of
``liMi``, does all the frame changes: ``f_parent = X f_child`` and (its transpose is the inverse
motion transform) ``v_child = X^T v_parent``.

Supported joints: 1-DoF revolute and prismatic about any axis (Pinocchio's ``RX/RY/RZ``,
``RevoluteUnaligned``, ``PX/PY/PZ``, ``PrismaticUnaligned``), in any tree (``model.parents``).
The joint armature is an argument (``(n,)`` array), not part of the chain: the plant puts its
implicit terms there.

Allocation-free: every hot function writes into the :class:`Work` record (Pinocchio's ``Data``)
made once by :func:`make_work`. Compiled with :func:`adrcarm._infra.jit.njit` (a disk cache that an
edit of any adrcarm source invalidates).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from .._infra.jit import njit

__all__ = ["Chain", "Work", "chain_from_model", "make_work", "rnea", "crba", "aba",
           "nonlinear_effects", "frame_positions", "REVOLUTE", "PRISMATIC"]

REVOLUTE, PRISMATIC = 0, 1

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


class Chain(NamedTuple):
    """The kinematic tree as arrays (frozen; Pinocchio's ``Model``). ``nb`` bodies = joints.

    parent : (nb,) int64, parent body of body k (``-1``: the universe); parent < k.
    kind : (nb,) int64, ``REVOLUTE`` or ``PRISMATIC``.
    axis : (nb, 3) unit joint axis in the joint frame.
    S : (nb, 6) motion subspace ``(0, axis)`` (revolute) or ``(axis, 0)`` (prismatic).
    unit_axis : (nb,) int64, the coordinate ``i`` where ``S`` is the unit vector ``e_i`` (joints
        about or along +x, +y or +z: the products with ``S`` are then a read), ``-1`` otherwise.
    R0, p0 : (nb, 3, 3), (nb, 3) ``model.jointPlacements`` (rotation, translation).
    I : (nb, 6, 6) spatial inertia of each body in its joint frame (``model.inertias``).
    a0 : (6,) spatial acceleration of the universe, ``-model.gravity``.
    """

    parent: np.ndarray
    kind: np.ndarray
    axis: np.ndarray
    S: np.ndarray
    unit_axis: np.ndarray
    R0: np.ndarray
    p0: np.ndarray
    I: np.ndarray
    a0: np.ndarray


class Work(NamedTuple):
    """Workspace of the algorithms (Pinocchio's ``Data``); one per concurrent user."""

    X: np.ndarray      # (nb, 6, 6) force transform of liMi
    v: np.ndarray      # (nb, 6) body velocities
    a: np.ndarray      # (nb, 6) body accelerations
    c: np.ndarray      # (nb, 6) velocity-product accelerations (ABA)
    f: np.ndarray      # (nb, 6) body forces (RNEA) / bias forces pA (ABA)
    IA: np.ndarray     # (nb, 6, 6) articulated (ABA) or composite (CRBA) inertias
    U: np.ndarray      # (nb, 6) IA S
    D: np.ndarray      # (nb,) S^T IA S + armature
    u: np.ndarray      # (nb,) tau - S^T pA
    t66: np.ndarray    # (6, 6) scratch
    zero: np.ndarray   # (nb,) zeros
    R: np.ndarray      # (nb, 3, 3) rotation of liMi
    P: np.ndarray      # (nb, 3) translation of liMi
    oR: np.ndarray     # (nb, 3, 3) rotation of oMi (frame_positions)
    oP: np.ndarray     # (nb, 3) translation of oMi
    path: np.ndarray   # (nb,) int64 scratch: a path to the root


def _spatial_inertia(mass, lever, inertia):
    """Pinocchio's inertia ``(m, c, I_c)`` as the 6x6 matrix mapping ``(v, w)`` to ``(f, n)``."""
    c = np.asarray(lever, float)
    cx = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
    M = np.zeros((6, 6))
    M[:3, :3] = mass * np.eye(3)
    M[:3, 3:] = -mass * cx
    M[3:, :3] = mass * cx
    M[3:, 3:] = np.asarray(inertia, float) - mass * cx @ cx
    return M


def chain_from_model(model) -> Chain:
    """The :class:`Chain` of a Pinocchio model whose joints are all 1-DoF revolute or prismatic.

    Raises ``ValueError`` naming the joint otherwise (e.g. a free-flyer, a spherical joint, or an
    unbounded revolute joint whose configuration is ``(cos, sin)``).
    """
    nb = model.njoints - 1
    if model.nq != nb or model.nv != nb:
        raise ValueError(f"chain_from_model: nq = {model.nq}, nv = {model.nv}, joints = {nb}: only "
                         "1-DoF joints are supported")
    parent = np.empty(nb, np.int64)
    kind = np.empty(nb, np.int64)
    axis = np.zeros((nb, 3))
    S = np.zeros((nb, 6))
    R0 = np.zeros((nb, 3, 3))
    p0 = np.zeros((nb, 3))
    I = np.zeros((nb, 6, 6))
    for k in range(nb):
        jid = k + 1
        jm = model.joints[jid]
        name = jm.shortname()
        if jm.idx_v != k or jm.idx_q != k:
            raise ValueError(f"chain_from_model: joint {model.names[jid]} has idx_v = {jm.idx_v}, "
                             f"expected {k} (joints in depth-first order)")
        if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
            kind[k], ax = REVOLUTE, _AXES[name[-1]]
        elif name in ("JointModelPX", "JointModelPY", "JointModelPZ"):
            kind[k], ax = PRISMATIC, _AXES[name[-1]]
        elif name == "JointModelRevoluteUnaligned":
            kind[k], ax = REVOLUTE, jm.extract().axis
        elif name == "JointModelPrismaticUnaligned":
            kind[k], ax = PRISMATIC, jm.extract().axis
        else:
            raise ValueError(f"chain_from_model: joint {model.names[jid]} is a {name}; supported: "
                             "1-DoF revolute and prismatic joints")
        ax = np.asarray(ax, float)
        axis[k] = ax / np.linalg.norm(ax)
        if kind[k] == REVOLUTE:
            S[k, 3:] = axis[k]
        else:
            S[k, :3] = axis[k]
        parent[k] = model.parents[jid] - 1
        if parent[k] >= k:
            raise ValueError(f"chain_from_model: joint {model.names[jid]} comes before its parent")
        M = model.jointPlacements[jid]
        R0[k], p0[k] = M.rotation, M.translation
        Y = model.inertias[jid]
        I[k] = _spatial_inertia(Y.mass, Y.lever, Y.inertia)
    g = np.asarray(model.gravity.vector, float)
    unit = np.array([int(np.flatnonzero(row)[0]) if np.count_nonzero(row) == 1 and row.max() == 1.0
                     else -1 for row in S], np.int64)
    return Chain(parent, kind, axis, S, unit, R0, p0, I, np.ascontiguousarray(-g))


def make_work(chain: Chain) -> Work:
    """A fresh workspace for ``chain``."""
    nb = chain.parent.shape[0]
    return Work(np.zeros((nb, 6, 6)), np.zeros((nb, 6)), np.zeros((nb, 6)), np.zeros((nb, 6)),
                np.zeros((nb, 6)), np.zeros((nb, 6, 6)), np.zeros((nb, 6)), np.zeros(nb),
                np.zeros(nb), np.zeros((6, 6)), np.zeros(nb), np.zeros((nb, 3, 3)), np.zeros((nb, 3)),
                np.zeros((nb, 3, 3)), np.zeros((nb, 3)), np.zeros(nb, np.int64))


# ---------------------------------------------------------------------------------- spatial algebra
# Every helper takes whole arrays and row indices, never a row view: a view made inside a compiled
# loop costs a reference-count round trip, and these run 6-20 times per body per call. Terms with a
# structural zero (the zero block of X, the zero entries of an axis-aligned S) are skipped, which
# leaves every sum's non-zero terms, and so its rounding, as they were.
@njit(inline="always")   # inlined in this module's callers only (docs: no cross-module inlining)
def _joint_placement(ch, k, qk, R, P):
    """``liMi = jointPlacement * X_J(q_k)`` of body ``k`` into ``R[k, :3, :3]`` (rotation) and
    ``P[k]`` (translation): Rodrigues' formula for a revolute joint, a shift along the axis for a
    prismatic one."""
    R0, P0 = ch.R0, ch.p0
    ax0, ax1, ax2 = ch.axis[k, 0], ch.axis[k, 1], ch.axis[k, 2]
    if ch.kind[k] == REVOLUTE:
        # R_J = cos I + sin [a]x + (1 - cos) a a^T;  R = R0 R_J
        cq, sq = math.cos(qk), math.sin(qk)
        vq = 1.0 - cq
        J00 = cq + vq * ax0 * ax0
        J01 = vq * ax0 * ax1 - sq * ax2
        J02 = vq * ax0 * ax2 + sq * ax1
        J10 = vq * ax1 * ax0 + sq * ax2
        J11 = cq + vq * ax1 * ax1
        J12 = vq * ax1 * ax2 - sq * ax0
        J20 = vq * ax2 * ax0 - sq * ax1
        J21 = vq * ax2 * ax1 + sq * ax0
        J22 = cq + vq * ax2 * ax2
        for r in range(3):
            R[k, r, 0] = R0[k, r, 0] * J00 + R0[k, r, 1] * J10 + R0[k, r, 2] * J20
            R[k, r, 1] = R0[k, r, 0] * J01 + R0[k, r, 1] * J11 + R0[k, r, 2] * J21
            R[k, r, 2] = R0[k, r, 0] * J02 + R0[k, r, 1] * J12 + R0[k, r, 2] * J22
            P[k, r] = P0[k, r]
    else:
        for r in range(3):
            for s in range(3):
                R[k, r, s] = R0[k, r, s]
            P[k, r] = P0[k, r] + qk * (R0[k, r, 0] * ax0 + R0[k, r, 1] * ax1 + R0[k, r, 2] * ax2)


@njit
def _placements(ch, wk, q):
    """``X[k]``: the force transform ``[[R, 0], [p^ R, R]]`` of ``liMi = placement * X_J(q_k)``
    (``R`` written by :func:`_joint_placement` straight into the top-left block)."""
    X, P = wk.X, wk.P
    for k in range(q.size):
        _joint_placement(ch, k, q[k], X, P)
        px, py, pz = P[k, 0], P[k, 1], P[k, 2]
        for s in range(3):
            r0, r1, r2 = X[k, 0, s], X[k, 1, s], X[k, 2, s]
            X[k, 0, s + 3] = 0.0
            X[k, 1, s + 3] = 0.0
            X[k, 2, s + 3] = 0.0
            X[k, 3, s + 3] = r0
            X[k, 4, s + 3] = r1
            X[k, 5, s + 3] = r2
            X[k, 3, s] = py * r2 - pz * r1   # (p x R)[:, s]
            X[k, 4, s] = pz * r0 - px * r2
            X[k, 5, s] = px * r1 - py * r0


@njit
def frame_positions(ch, wk, Q, joint, p_frame, out):
    """Forward kinematics of a frame on many configurations: ``out[r]`` ``(3,)`` is the origin
    of the frame at ``p_frame`` in body ``joint``'s frame, in the universe, for ``q = Q[r]``
    (``oMi = oMparent liMi`` from the root; ``pin.forwardKinematics`` + ``updateFramePlacement``
    of a frame whose parent joint is ``joint + 1``). ``Q`` is ``(N, nb)``, ``out`` ``(N, 3)``."""
    parent = ch.parent
    R, P, oR, oP = wk.R, wk.P, wk.oR, wk.oP
    path = wk.path
    m = 0
    j = joint
    while j >= 0:              # the bodies from the frame's joint down to the root
        path[m] = j
        m += 1
        j = parent[j]
    for row in range(Q.shape[0]):
        for i in range(m - 1, -1, -1):
            k = path[i]
            _joint_placement(ch, k, Q[row, k], R, P)
            pk = parent[k]
            if pk < 0:
                for a in range(3):
                    for b in range(3):
                        oR[k, a, b] = R[k, a, b]
                    oP[k, a] = P[k, a]
            else:
                for a in range(3):
                    for b in range(3):
                        oR[k, a, b] = oR[pk, a, 0] * R[k, 0, b] + oR[pk, a, 1] * R[k, 1, b] + \
                            oR[pk, a, 2] * R[k, 2, b]
                    oP[k, a] = oP[pk, a] + oR[pk, a, 0] * P[k, 0] + oR[pk, a, 1] * P[k, 1] + \
                        oR[pk, a, 2] * P[k, 2]
        for a in range(3):
            out[row, a] = oP[joint, a] + oR[joint, a, 0] * p_frame[0] + oR[joint, a, 1] * p_frame[1] + \
                oR[joint, a, 2] * p_frame[2]


@njit
def _motion_from_parent(X, k, src, p, dst):
    """``dst[k] = X[k]^T src[p]``: a parent-frame motion vector in body ``k``'s frame
    (``liMi.actInv``). ``X[:3, 3:]`` is zero, so the angular part needs only ``X[3:, 3:]``."""
    for r in range(3):
        s = 0.0
        for m in range(6):
            s += X[k, m, r] * src[p, m]
        dst[k, r] = s
    for r in range(3, 6):
        s = 0.0
        for m in range(3, 6):
            s += X[k, m, r] * src[p, m]
        dst[k, r] = s


@njit
def _add_force_to_parent(X, k, f, p):
    """``f[p] += X[k] f[k]`` (``liMi.act`` on a force; ``X[:3, 3:]`` is zero)."""
    for r in range(3):
        s = 0.0
        for m in range(3):
            s += X[k, r, m] * f[k, m]
        f[p, r] += s
    for r in range(3, 6):
        s = 0.0
        for m in range(6):
            s += X[k, r, m] * f[k, m]
        f[p, r] += s


@njit
def _add_inertia_to_parent(X, k, I, p, tmp):
    """``I[p] += X[k] I[k] X[k]^T`` (a symmetric 6x6 inertia carried to the parent frame;
    ``X[:3, 3:]`` is zero, and only the upper triangle is computed)."""
    for r in range(6):
        k1 = 6 if r >= 3 else 3
        for s in range(6):
            acc = 0.0
            for m in range(k1):
                acc += X[k, r, m] * I[k, m, s]
            tmp[r, s] = acc
    for r in range(6):
        for s in range(r, 6):
            k1 = 3 if s < 3 else 6
            acc = 0.0
            for m in range(k1):
                acc += tmp[r, m] * X[k, s, m]
            I[p, r, s] += acc
            if s != r:
                I[p, s, r] += acc


@njit
def _add_velocity_product(V, S, k, scale, C):
    """``C[k] += scale * (V[k] x S[k])``, the spatial motion cross product (``v x (S qd)``)."""
    vl0, vl1, vl2, w0, w1, w2 = V[k, 0], V[k, 1], V[k, 2], V[k, 3], V[k, 4], V[k, 5]
    ml0, ml1, ml2, mw0, mw1, mw2 = S[k, 0], S[k, 1], S[k, 2], S[k, 3], S[k, 4], S[k, 5]
    C[k, 0] += scale * (w1 * ml2 - w2 * ml1 + vl1 * mw2 - vl2 * mw1)
    C[k, 1] += scale * (w2 * ml0 - w0 * ml2 + vl2 * mw0 - vl0 * mw2)
    C[k, 2] += scale * (w0 * ml1 - w1 * ml0 + vl0 * mw1 - vl1 * mw0)
    C[k, 3] += scale * (w1 * mw2 - w2 * mw1)
    C[k, 4] += scale * (w2 * mw0 - w0 * mw2)
    C[k, 5] += scale * (w0 * mw1 - w1 * mw0)


@njit
def _bias_force(I, V, k, F):
    """``F[k] = V[k] x* (I[k] V[k])``, the gyroscopic force of body ``k`` moving at ``V[k]``."""
    vl0, vl1, vl2, w0, w1, w2 = V[k, 0], V[k, 1], V[k, 2], V[k, 3], V[k, 4], V[k, 5]
    h0 = I[k, 0, 0] * vl0 + I[k, 0, 1] * vl1 + I[k, 0, 2] * vl2 + I[k, 0, 3] * w0 + I[k, 0, 4] * w1 + I[k, 0, 5] * w2
    h1 = I[k, 1, 0] * vl0 + I[k, 1, 1] * vl1 + I[k, 1, 2] * vl2 + I[k, 1, 3] * w0 + I[k, 1, 4] * w1 + I[k, 1, 5] * w2
    h2 = I[k, 2, 0] * vl0 + I[k, 2, 1] * vl1 + I[k, 2, 2] * vl2 + I[k, 2, 3] * w0 + I[k, 2, 4] * w1 + I[k, 2, 5] * w2
    h3 = I[k, 3, 0] * vl0 + I[k, 3, 1] * vl1 + I[k, 3, 2] * vl2 + I[k, 3, 3] * w0 + I[k, 3, 4] * w1 + I[k, 3, 5] * w2
    h4 = I[k, 4, 0] * vl0 + I[k, 4, 1] * vl1 + I[k, 4, 2] * vl2 + I[k, 4, 3] * w0 + I[k, 4, 4] * w1 + I[k, 4, 5] * w2
    h5 = I[k, 5, 0] * vl0 + I[k, 5, 1] * vl1 + I[k, 5, 2] * vl2 + I[k, 5, 3] * w0 + I[k, 5, 4] * w1 + I[k, 5, 5] * w2
    # v x* h = (w x h_f, w x h_n + v_l x h_f)
    F[k, 0] = w1 * h2 - w2 * h1
    F[k, 1] = w2 * h0 - w0 * h2
    F[k, 2] = w0 * h1 - w1 * h0
    F[k, 3] = w1 * h5 - w2 * h4 + vl1 * h2 - vl2 * h1
    F[k, 4] = w2 * h3 - w0 * h5 + vl2 * h0 - vl0 * h2
    F[k, 5] = w0 * h4 - w1 * h3 + vl0 * h1 - vl1 * h0


@njit
def _add_inertia_times(I, k, A, F):
    """``F[k] += I[k] A[k]``."""
    for r in range(6):
        acc = 0.0
        for s in range(6):
            acc += I[k, r, s] * A[k, s]
        F[k, r] += acc


@njit
def _add_motion_subspace(S, e, k, x, V):
    """``V[k] += S[k] x`` (``e[k] >= 0``: S is the unit vector of coordinate ``e[k]``)."""
    if e[k] >= 0:
        V[k, e[k]] += x
    else:
        for r in range(6):
            V[k, r] += S[k, r] * x


@njit
def _project(S, e, k, F, i):
    """``S[k]^T F[i]``: a spatial force projected on joint ``k``'s axis."""
    if e[k] >= 0:
        return F[i, e[k]]
    acc = 0.0
    for r in range(6):
        acc += S[k, r] * F[i, r]
    return acc


@njit
def _inertia_times_subspace(S, e, k, IA, U):
    """``U[k] = IA[k] S[k]``."""
    if e[k] >= 0:
        for r in range(6):
            U[k, r] = IA[k, r, e[k]]
    else:
        for r in range(6):
            acc = 0.0
            for s in range(6):
                acc += IA[k, r, s] * S[k, s]
            U[k, r] = acc


# ---------------------------------------------------------------------------------- algorithms
@njit
def rnea(ch, wk, q, qd, qdd, tau_out):
    """Recursive Newton-Euler inverse dynamics ``tau = M(q) qdd + C(q, qd) qd + g(q)``.

    Featherstone (2008) Table 5.1, as ``pinocchio::rnea``: a forward pass of body velocities,
    accelerations (the universe accelerating at ``-g``) and Newton-Euler forces, a backward pass
    projecting each force on its joint and adding it to the parent's. No armature.
    """
    parent = ch.parent
    nb = q.size
    _placements(ch, wk, q)
    X, V, A, F, S, e, I = wk.X, wk.v, wk.a, wk.f, ch.S, ch.unit_axis, ch.I
    a0 = ch.a0.reshape((1, 6))
    for k in range(nb):
        p = parent[k]
        if p >= 0:
            _motion_from_parent(X, k, V, p, V)
            _motion_from_parent(X, k, A, p, A)
        else:
            for r in range(6):
                V[k, r] = 0.0
            _motion_from_parent(X, k, a0, 0, A)
        _add_motion_subspace(S, e, k, qd[k], V)
        _add_motion_subspace(S, e, k, qdd[k], A)
        _add_velocity_product(V, S, k, qd[k], A)      # v x (S qd)
        _bias_force(I, V, k, F)
        _add_inertia_times(I, k, A, F)
    for k in range(nb - 1, -1, -1):
        tau_out[k] = _project(S, e, k, F, k)
        p = parent[k]
        if p >= 0:
            _add_force_to_parent(X, k, F, p)


@njit
def nonlinear_effects(ch, wk, q, qd, out):
    """``C(q, qd) qd + g(q)``: :func:`rnea` at zero acceleration."""
    rnea(ch, wk, q, qd, wk.zero, out)


@njit
def crba(ch, wk, q, armature, M_out):
    """Composite-rigid-body algorithm: the joint-space inertia ``M(q) + diag(armature)``, full.

    Featherstone (2008) Table 6.2, as ``pinocchio::crba``: composite inertias accumulated from
    the leaves, each column ``M[:, k]`` the composite inertia's force ``IC_k S_k`` carried down
    the path to the root and projected on each joint on it. Both triangles are filled.
    """
    t66 = wk.t66
    parent = ch.parent
    nb = q.size
    _placements(ch, wk, q)
    X, IC, S, e, I, Fc = wk.X, wk.IA, ch.S, ch.unit_axis, ch.I, wk.U
    for k in range(nb):
        for j in range(nb):
            M_out[k, j] = 0.0      # entries of bodies on other branches of a tree stay zero
        for r in range(6):
            for s in range(6):
                IC[k, r, s] = I[k, r, s]
    for k in range(nb - 1, -1, -1):
        # the column's force IC_k S_k, carried down the path in row k of Fc (then in the rows of
        # the bodies it passes, which no later column of this pass reads before writing)
        _inertia_times_subspace(S, e, k, IC, Fc)
        M_out[k, k] = armature[k] + _project(S, e, k, Fc, k)
        j = k
        while parent[j] >= 0:
            pj = parent[j]
            for r in range(6):
                Fc[pj, r] = 0.0
            _add_force_to_parent(X, j, Fc, pj)
            j = pj
            m = _project(S, e, j, Fc, j)
            M_out[j, k] = m
            M_out[k, j] = m
        p = parent[k]
        if p >= 0:
            _add_inertia_to_parent(X, k, IC, p, t66)


@njit
def aba(ch, wk, q, qd, tau, armature, qdd_out):
    """Articulated-body forward dynamics ``qdd = (M(q) + diag(armature))^-1 (tau - C qd - g)``.

    Featherstone (2008) Table 7.1, as ``pinocchio::aba``: a forward pass of velocities,
    velocity-product accelerations and bias forces; a backward pass of articulated inertias
    ``IA - U U^T / D`` (``U = IA S``, ``D = S^T U + armature``) and bias forces carried to each
    parent; a forward pass of accelerations (the universe accelerating at ``-g``).
    """
    t66 = wk.t66
    parent, wk_D, wk_u = ch.parent, wk.D, wk.u
    nb = q.size
    _placements(ch, wk, q)
    X, V, A, C, pA, IA, U, S, e, I = wk.X, wk.v, wk.a, wk.c, wk.f, wk.IA, wk.U, ch.S, ch.unit_axis, ch.I
    a0 = ch.a0.reshape((1, 6))
    for k in range(nb):
        p = parent[k]
        if p >= 0:
            _motion_from_parent(X, k, V, p, V)
        else:
            for r in range(6):
                V[k, r] = 0.0
        _add_motion_subspace(S, e, k, qd[k], V)
        for r in range(6):
            C[k, r] = 0.0
        _add_velocity_product(V, S, k, qd[k], C)       # c = v x (S qd)
        _bias_force(I, V, k, pA)                       # pA = v x* (I v)
        for r in range(6):
            for s in range(6):
                IA[k, r, s] = I[k, r, s]
    for k in range(nb - 1, -1, -1):
        _inertia_times_subspace(S, e, k, IA, U)
        D = armature[k] + _project(S, e, k, U, k)
        wk_D[k] = D
        u = tau[k] - _project(S, e, k, pA, k)
        wk_u[k] = u
        p = parent[k]
        if p >= 0:
            # IA <- IA - U U^T / D ; pA <- pA + IA c + U u / D, then carried to the parent
            invD = 1.0 / D
            for r in range(6):
                for s in range(6):
                    IA[k, r, s] -= U[k, r] * U[k, s] * invD
            for r in range(6):
                acc = pA[k, r] + U[k, r] * u * invD
                for s in range(6):
                    acc += IA[k, r, s] * C[k, s]
                pA[k, r] = acc
            _add_force_to_parent(X, k, pA, p)
            _add_inertia_to_parent(X, k, IA, p, t66)
    for k in range(nb):
        p = parent[k]
        if p >= 0:
            _motion_from_parent(X, k, A, p, A)
        else:
            _motion_from_parent(X, k, a0, 0, A)
        for r in range(6):
            A[k, r] += C[k, r]
        ua = 0.0
        for r in range(6):
            ua += U[k, r] * A[k, r]
        qdd = (wk_u[k] - ua) / wk_D[k]
        qdd_out[k] = qdd
        _add_motion_subspace(S, e, k, qdd, A)
