"""Build Pinocchio models from D-H tables and add payloads.

The Pinocchio model holds the links (and the payload) only: no armature, no friction. The robot's
own functions add the reflected rotor inertia and friction (see :mod:`adrcarm.robot.robot`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .description import KinematicDescription, LinkInertia, Payload

__all__ = ["rot_x", "rot_z", "se3", "rpy_to_matrix", "dh_joint_placements", "build_dh_model",
           "add_payload", "FLANGE_FRAME", "TOOL_FRAME"]

FLANGE_FRAME = "flange"
TOOL_FRAME = "tool"


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix about x by ``a`` [rad]."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation matrix about z by ``a`` [rad]."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def se3(R=None, p=None) -> pin.SE3:
    """A ``pin.SE3`` from a rotation ``R`` (3, 3) and translation ``p`` (3,) [m]."""
    R = np.eye(3) if R is None else np.asarray(R, dtype=float)
    p = np.zeros(3) if p is None else np.asarray(p, dtype=float)
    return pin.SE3(R, p)


def rpy_to_matrix(rpy) -> np.ndarray:
    """Roll-pitch-yaw [rad] to a rotation matrix ``Rz(yaw) Ry(pitch) Rx(roll)`` (URDF convention)."""
    return pin.rpy.rpyToMatrix(float(rpy[0]), float(rpy[1]), float(rpy[2]))


def _mdh_placement(j) -> pin.SE3:
    # Rx(alpha) Tx(a) Tz(d) Rz(theta_offset): rotation Rx Rz, translation Rx (a, 0, d)
    Rx = rot_x(j.alpha)
    return se3(Rx @ rot_z(j.theta_offset), Rx @ np.array([j.a, 0.0, j.d]))


def _dh_tail(j) -> pin.SE3:
    # standard DH: frame_i = joint_i * Tz(d) Tx(a) Rx(alpha)
    return se3(rot_x(j.alpha), np.array([j.a, 0.0, j.d]))


def dh_joint_placements(kin: KinematicDescription):
    """Joint placements and link-frame offsets of a D-H table.

    Returns
    -------
    placements : list of pin.SE3
        Placement of Pinocchio joint ``i`` in its parent joint frame (joint 1: in the reference
        frame, base transform included).
    link_frames : list of pin.SE3
        Pose of D-H frame ``i`` in Pinocchio joint ``i``'s frame (identity for MDH; for standard DH
        ``Tz(d_i) Tx(a_i) Rx(alpha_i)``, because standard-DH frame ``i`` sits on axis ``i + 1``).
    """
    base = pin.SE3(np.asarray(kin.base, dtype=float))
    placements, link_frames = [], []
    if kin.convention == "mdh":
        for i, j in enumerate(kin.joints):
            P = _mdh_placement(j)
            placements.append(base * P if i == 0 else P)
            link_frames.append(pin.SE3.Identity())
    elif kin.convention == "dh":
        prev_tail = base
        for j in kin.joints:
            placements.append(prev_tail * se3(rot_z(j.theta_offset)))
            tail = _dh_tail(j)
            link_frames.append(tail)
            prev_tail = tail
    else:  # pragma: no cover - validated by the loader
        raise ValueError(f"unknown convention {kin.convention!r}")
    return placements, link_frames


def _to_pin_inertia(link: LinkInertia | Payload, X: pin.SE3) -> pin.Inertia:
    I = pin.Inertia(float(link.mass), np.asarray(link.com, dtype=float),
                    np.asarray(link.inertia, dtype=float))
    return X.act(I)


def build_dh_model(name: str, kin: KinematicDescription, links) -> pin.Model:
    """Build a Pinocchio model (links only, no payload) from a D-H table.

    Parameters
    ----------
    name : str
        Model name.
    kin : KinematicDescription
        D-H table, base and tool transforms.
    links : sequence of LinkInertia
        Inertia of link ``i`` in D-H frame ``i``.

    Returns
    -------
    pin.Model
        One revolute-z joint per row named ``joint1..n``, bodies ``link1..n``, operational frames
        ``dh1..dhn`` (the D-H frames), ``flange`` (D-H frame n) and ``tool`` (the tool point).
        Joint limits are copied into ``lowerPositionLimit``/``upperPositionLimit``/``velocityLimit``.
    """
    model = pin.Model()
    model.name = name
    placements, link_frames = dh_joint_placements(kin)
    parent = 0
    prev_frame = 0
    for i, (j, P, X, link) in enumerate(zip(kin.joints, placements, link_frames, links), start=1):
        jid = model.addJoint(parent, pin.JointModelRZ(), P, f"joint{i}")
        model.appendBodyToJoint(jid, _to_pin_inertia(link, X), pin.SE3.Identity())
        jfid = model.addJointFrame(jid, prev_frame)
        prev_frame = model.addBodyFrame(f"link{i}", jid, pin.SE3.Identity(), jfid)
        model.addFrame(pin.Frame(f"dh{i}", jid, X, pin.FrameType.OP_FRAME))
        parent = jid
    Xn = link_frames[-1]
    model.addFrame(pin.Frame(FLANGE_FRAME, parent, Xn, pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame(TOOL_FRAME, parent, Xn * pin.SE3(np.asarray(kin.tool, dtype=float)),
                             pin.FrameType.OP_FRAME))
    model.lowerPositionLimit = np.array([j.q_min for j in kin.joints])
    model.upperPositionLimit = np.array([j.q_max for j in kin.joints])
    model.velocityLimit = np.array([min(j.qd_max, 1e10) for j in kin.joints])
    model.effortLimit = np.full(model.nv, 1e10)
    return model


def add_payload(model: pin.Model, payload: Payload, joint_id: int,
                flange_in_joint: pin.SE3) -> pin.Model:
    """Return a copy of ``model`` with ``payload`` appended to the body of ``joint_id``.

    Parameters
    ----------
    model : pin.Model
        Model of the links.
    payload : Payload
        Mass [kg], COM [m] and inertia [kg m^2] in the flange frame.
    joint_id : int
        Joint that carries the flange.
    flange_in_joint : pin.SE3
        Pose of the flange frame in that joint's frame.
    """
    out = pin.Model(model)
    if payload.mass > 0.0 or np.any(np.asarray(payload.inertia) != 0.0):
        out.inertias[joint_id] = out.inertias[joint_id] + _to_pin_inertia(payload, flange_in_joint)
    return out
