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
made once by :func:`make_work`. Compiled with :func:`adrcarm._jit.njit` (a disk cache that an
edit of any adrcarm source invalidates).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from .._jit import njit

__all__ = ["Chain", "Work", "chain_from_model", "make_work", "rnea", "crba", "aba",
           "nonlinear_effects", "REVOLUTE", "PRISMATIC"]

REVOLUTE, PRISMATIC = 0, 1

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


class Chain(NamedTuple):
    """The kinematic tree as arrays (frozen; Pinocchio's ``Model``). ``nb`` bodies = joints.

    parent : (nb,) int64, parent body of body k (``-1``: the universe); parent < k.
    kind : (nb,) int64, ``REVOLUTE`` or ``PRISMATIC``.
    axis : (nb, 3) unit joint axis in the joint frame.
    S : (nb, 6) motion subspace ``(0, axis)`` (revolute) or ``(axis, 0)`` (prismatic).
    R0, p0 : (nb, 3, 3), (nb, 3) ``model.jointPlacements`` (rotation, translation).
    I : (nb, 6, 6) spatial inertia of each body in its joint frame (``model.inertias``).
    a0 : (6,) spatial acceleration of the universe, ``-model.gravity``.
    """

    parent: np.ndarray
    kind: np.ndarray
    axis: np.ndarray
    S: np.ndarray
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
    t6: np.ndarray     # (6,) scratch
    t6b: np.ndarray    # (6,) scratch
    t66: np.ndarray    # (6, 6) scratch
    zero: np.ndarray   # (nb,) zeros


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
    return Chain(parent, kind, axis, S, R0, p0, I, np.ascontiguousarray(-g))


def make_work(chain: Chain) -> Work:
    """A fresh workspace for ``chain``."""
    nb = chain.parent.shape[0]
    return Work(np.zeros((nb, 6, 6)), np.zeros((nb, 6)), np.zeros((nb, 6)), np.zeros((nb, 6)),
                np.zeros((nb, 6)), np.zeros((nb, 6, 6)), np.zeros((nb, 6)), np.zeros(nb),
                np.zeros(nb), np.zeros(6), np.zeros(6), np.zeros((6, 6)), np.zeros(nb))


# ---------------------------------------------------------------------------------- spatial algebra
@njit
def _placements(ch, wk, q):
    """``X[k]``: the force transform ``[[R, 0], [p^ R, R]]`` of ``liMi = placement * X_J(q_k)``."""
    for k in range(q.size):
        X = wk.X[k]
        ax0, ax1, ax2 = ch.axis[k, 0], ch.axis[k, 1], ch.axis[k, 2]
        R0 = ch.R0[k]
        p0 = ch.p0[k]
        if ch.kind[k] == REVOLUTE:
            # Rodrigues: R_J = cos I + sin [a]x + (1 - cos) a a^T;  R = R0 R_J
            cq, sq = math.cos(q[k]), math.sin(q[k])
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
                X[r, 0] = R0[r, 0] * J00 + R0[r, 1] * J10 + R0[r, 2] * J20
                X[r, 1] = R0[r, 0] * J01 + R0[r, 1] * J11 + R0[r, 2] * J21
                X[r, 2] = R0[r, 0] * J02 + R0[r, 1] * J12 + R0[r, 2] * J22
            px, py, pz = p0[0], p0[1], p0[2]
        else:
            for r in range(3):
                for s in range(3):
                    X[r, s] = R0[r, s]
            px = p0[0] + q[k] * (R0[0, 0] * ax0 + R0[0, 1] * ax1 + R0[0, 2] * ax2)
            py = p0[1] + q[k] * (R0[1, 0] * ax0 + R0[1, 1] * ax1 + R0[1, 2] * ax2)
            pz = p0[2] + q[k] * (R0[2, 0] * ax0 + R0[2, 1] * ax1 + R0[2, 2] * ax2)
        for s in range(3):
            r0, r1, r2 = X[0, s], X[1, s], X[2, s]
            X[0, s + 3] = 0.0
            X[1, s + 3] = 0.0
            X[2, s + 3] = 0.0
            X[3, s + 3] = r0
            X[4, s + 3] = r1
            X[5, s + 3] = r2
            X[3, s] = py * r2 - pz * r1   # (p x R)[:, s]
            X[4, s] = pz * r0 - px * r2
            X[5, s] = px * r1 - py * r0


@njit
def _motion_from_parent(X, m_parent, out):
    """``out = X^T m_parent``: a parent-frame motion vector in the child frame (``liMi.actInv``).
    ``X[:3, 3:]`` is zero, so the angular part needs only ``X[3:, 3:]``."""
    for r in range(3):
        s = 0.0
        for k in range(6):
            s += X[k, r] * m_parent[k]
        out[r] = s
    for r in range(3, 6):
        s = 0.0
        for k in range(3, 6):
            s += X[k, r] * m_parent[k]
        out[r] = s


@njit
def _add_force_to_parent(X, f_child, f_parent):
    """``f_parent += X f_child`` (``liMi.act`` on a force; ``X[:3, 3:]`` is zero)."""
    for r in range(3):
        s = 0.0
        for k in range(3):
            s += X[r, k] * f_child[k]
        f_parent[r] += s
    for r in range(3, 6):
        s = 0.0
        for k in range(6):
            s += X[r, k] * f_child[k]
        f_parent[r] += s


@njit
def _add_inertia_to_parent(X, I_child, tmp, I_parent):
    """``I_parent += X I_child X^T`` (a symmetric 6x6 inertia carried to the parent frame;
    ``X[:3, 3:]`` is zero, and only the upper triangle is computed)."""
    for r in range(6):
        k1 = 6 if r >= 3 else 3
        for s in range(6):
            acc = 0.0
            for k in range(k1):
                acc += X[r, k] * I_child[k, s]
            tmp[r, s] = acc
    for r in range(6):
        for s in range(r, 6):
            k1 = 3 if s < 3 else 6
            acc = 0.0
            for k in range(k1):
                acc += tmp[r, k] * X[s, k]
            I_parent[r, s] += acc
            if s != r:
                I_parent[s, r] += acc


@njit
def _cross_motion_add(v, m, scale, out):
    """``out += scale * (v x m)``, the spatial motion cross product."""
    vl0, vl1, vl2, w0, w1, w2 = v[0], v[1], v[2], v[3], v[4], v[5]
    ml0, ml1, ml2, mw0, mw1, mw2 = m[0], m[1], m[2], m[3], m[4], m[5]
    out[0] += scale * (w1 * ml2 - w2 * ml1 + vl1 * mw2 - vl2 * mw1)
    out[1] += scale * (w2 * ml0 - w0 * ml2 + vl2 * mw0 - vl0 * mw2)
    out[2] += scale * (w0 * ml1 - w1 * ml0 + vl0 * mw1 - vl1 * mw0)
    out[3] += scale * (w1 * mw2 - w2 * mw1)
    out[4] += scale * (w2 * mw0 - w0 * mw2)
    out[5] += scale * (w0 * mw1 - w1 * mw0)


@njit
def _bias_force(I, v, out):
    """``out = v x* (I v)``, the gyroscopic force of a body moving at ``v``."""
    h0 = I[0, 0] * v[0] + I[0, 1] * v[1] + I[0, 2] * v[2] + I[0, 3] * v[3] + I[0, 4] * v[4] + I[0, 5] * v[5]
    h1 = I[1, 0] * v[0] + I[1, 1] * v[1] + I[1, 2] * v[2] + I[1, 3] * v[3] + I[1, 4] * v[4] + I[1, 5] * v[5]
    h2 = I[2, 0] * v[0] + I[2, 1] * v[1] + I[2, 2] * v[2] + I[2, 3] * v[3] + I[2, 4] * v[4] + I[2, 5] * v[5]
    h3 = I[3, 0] * v[0] + I[3, 1] * v[1] + I[3, 2] * v[2] + I[3, 3] * v[3] + I[3, 4] * v[4] + I[3, 5] * v[5]
    h4 = I[4, 0] * v[0] + I[4, 1] * v[1] + I[4, 2] * v[2] + I[4, 3] * v[3] + I[4, 4] * v[4] + I[4, 5] * v[5]
    h5 = I[5, 0] * v[0] + I[5, 1] * v[1] + I[5, 2] * v[2] + I[5, 3] * v[3] + I[5, 4] * v[4] + I[5, 5] * v[5]
    vl0, vl1, vl2, w0, w1, w2 = v[0], v[1], v[2], v[3], v[4], v[5]
    # v x* h = (w x h_f, w x h_n + v_l x h_f)
    out[0] = w1 * h2 - w2 * h1
    out[1] = w2 * h0 - w0 * h2
    out[2] = w0 * h1 - w1 * h0
    out[3] = w1 * h5 - w2 * h4 + vl1 * h2 - vl2 * h1
    out[4] = w2 * h3 - w0 * h5 + vl2 * h0 - vl0 * h2
    out[5] = w0 * h4 - w1 * h3 + vl0 * h1 - vl1 * h0


@njit
def _add_inertia_times(I, m, out):
    """``out += I m``."""
    for r in range(6):
        acc = 0.0
        for s in range(6):
            acc += I[r, s] * m[s]
        out[r] += acc


# ---------------------------------------------------------------------------------- algorithms
@njit
def rnea(ch, wk, q, qd, qdd, tau_out):
    """Recursive Newton-Euler inverse dynamics ``tau = M(q) qdd + C(q, qd) qd + g(q)``.

    Featherstone (2008) Table 5.1, as ``pinocchio::rnea``: a forward pass of body velocities,
    accelerations (the universe accelerating at ``-g``) and Newton-Euler forces, a backward pass
    projecting each force on its joint and adding it to the parent's. No armature.
    """
    nb = q.size
    _placements(ch, wk, q)
    for k in range(nb):
        p = ch.parent[k]
        v, a, S, X = wk.v[k], wk.a[k], ch.S[k], wk.X[k]
        if p >= 0:
            _motion_from_parent(X, wk.v[p], v)
            _motion_from_parent(X, wk.a[p], a)
        else:
            for r in range(6):
                v[r] = 0.0
            _motion_from_parent(X, ch.a0, a)
        for r in range(6):
            v[r] += S[r] * qd[k]
            a[r] += S[r] * qdd[k]
        _cross_motion_add(v, S, qd[k], a)      # v x (S qd)
        _bias_force(ch.I[k], v, wk.f[k])
        _add_inertia_times(ch.I[k], a, wk.f[k])
    for k in range(nb - 1, -1, -1):
        f, S = wk.f[k], ch.S[k]
        s = 0.0
        for r in range(6):
            s += S[r] * f[r]
        tau_out[k] = s
        p = ch.parent[k]
        if p >= 0:
            _add_force_to_parent(wk.X[k], f, wk.f[p])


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
    nb = q.size
    _placements(ch, wk, q)
    for k in range(nb):
        for j in range(nb):
            M_out[k, j] = 0.0      # entries of bodies on other branches of a tree stay zero
        for r in range(6):
            for s in range(6):
                wk.IA[k, r, s] = ch.I[k, r, s]
    F = wk.t6
    for k in range(nb - 1, -1, -1):
        IC, S = wk.IA[k], ch.S[k]
        for r in range(6):
            acc = 0.0
            for s in range(6):
                acc += IC[r, s] * S[s]
            F[r] = acc
        m = armature[k]
        for r in range(6):
            m += S[r] * F[r]
        M_out[k, k] = m
        j = k
        while ch.parent[j] >= 0:
            X = wk.X[j]
            Fp = wk.t6b
            for r in range(6):
                acc = 0.0
                for s in range(6):
                    acc += X[r, s] * F[s]
                Fp[r] = acc
            for r in range(6):
                F[r] = Fp[r]
            j = ch.parent[j]
            Sj = ch.S[j]
            m = 0.0
            for r in range(6):
                m += Sj[r] * F[r]
            M_out[j, k] = m
            M_out[k, j] = m
        p = ch.parent[k]
        if p >= 0:
            _add_inertia_to_parent(wk.X[k], IC, wk.t66, wk.IA[p])


@njit
def aba(ch, wk, q, qd, tau, armature, qdd_out):
    """Articulated-body forward dynamics ``qdd = (M(q) + diag(armature))^-1 (tau - C qd - g)``.

    Featherstone (2008) Table 7.1, as ``pinocchio::aba``: a forward pass of velocities,
    velocity-product accelerations and bias forces; a backward pass of articulated inertias
    ``IA - U U^T / D`` (``U = IA S``, ``D = S^T U + armature``) and bias forces carried to each
    parent; a forward pass of accelerations (the universe accelerating at ``-g``).
    """
    nb = q.size
    _placements(ch, wk, q)
    for k in range(nb):
        p = ch.parent[k]
        v, c, S, X = wk.v[k], wk.c[k], ch.S[k], wk.X[k]
        if p >= 0:
            _motion_from_parent(X, wk.v[p], v)
        else:
            for r in range(6):
                v[r] = 0.0
        for r in range(6):
            v[r] += S[r] * qd[k]
            c[r] = 0.0
        _cross_motion_add(v, S, qd[k], c)       # c = v x (S qd)
        _bias_force(ch.I[k], v, wk.f[k])        # pA = v x* (I v)
        IA, I = wk.IA[k], ch.I[k]
        for r in range(6):
            for s in range(6):
                IA[r, s] = I[r, s]
    for k in range(nb - 1, -1, -1):
        IA, S, U, pA = wk.IA[k], ch.S[k], wk.U[k], wk.f[k]
        for r in range(6):
            acc = 0.0
            for s in range(6):
                acc += IA[r, s] * S[s]
            U[r] = acc
        D = armature[k]
        sp = 0.0
        for r in range(6):
            D += S[r] * U[r]
            sp += S[r] * pA[r]
        wk.D[k] = D
        u = tau[k] - sp
        wk.u[k] = u
        p = ch.parent[k]
        if p >= 0:
            # IA <- IA - U U^T / D ; pA <- pA + IA c + U u / D, then carried to the parent
            invD = 1.0 / D
            for r in range(6):
                for s in range(6):
                    IA[r, s] -= U[r] * U[s] * invD
            c = wk.c[k]
            t = wk.t6
            for r in range(6):
                acc = pA[r] + U[r] * u * invD
                for s in range(6):
                    acc += IA[r, s] * c[s]
                t[r] = acc
            _add_force_to_parent(wk.X[k], t, wk.f[p])
            _add_inertia_to_parent(wk.X[k], IA, wk.t66, wk.IA[p])
    for k in range(nb):
        p = ch.parent[k]
        a, S, U, c = wk.a[k], ch.S[k], wk.U[k], wk.c[k]
        if p >= 0:
            _motion_from_parent(wk.X[k], wk.a[p], a)
        else:
            _motion_from_parent(wk.X[k], ch.a0, a)
        for r in range(6):
            a[r] += c[r]
        ua = 0.0
        for r in range(6):
            ua += U[r] * a[r]
        qdd = (wk.u[k] - ua) / wk.D[k]
        qdd_out[k] = qdd
        for r in range(6):
            a[r] += S[r] * qdd
