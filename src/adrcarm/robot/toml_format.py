"""The robot TOML format (docs/robot-files.md): a D-H robot with its links, drives and friction,
and the tables a URDF robot's drive file shares with it (units, tool, payload, limits, drives,
friction).

Every mistake in a file becomes one :class:`~adrcarm.errors.ConfigError` that names the file, the
key, the value and the fix (through :mod:`adrcarm._infra.schema`); physically implausible values
are refused or warned about by :mod:`adrcarm.robot.plausibility`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._infra.schema import check_table, numbers, scalar
from ..errors import ConfigError
from .._infra.toml import read_toml
from .description import (DHJoint, Drives, Friction, KinematicDescription, LinkInertia, Payload,
                          frozen_array)
from .build import FLANGE_FRAME, TOOL_FRAME, build_dh_model, rpy_to_matrix
from .plausibility import Plausibility
from .robot import Robot

__all__ = ["load_robot_toml"]

_LENGTH = {"m": 1.0, "mm": 1e-3}
_ANGLE = {"rad": 1.0, "deg": math.pi / 180.0}

_ROBOT_KEYS = {"name", "convention", "units", "joints", "links", "payload", "base", "tool",
               "q_home", "drives", "friction", "accept_unusual"}
_ROBOT_REQUIRED = {"name", "convention", "joints", "links", "drives"}
_DRIVES_FILE_KEYS = {"name", "units", "tool_frame", "tool", "payload", "q_home", "q_min", "q_max",
                     "qd_max", "drives", "friction", "accept_unusual", "urdf", "locked_joints"}
_DRIVES_FILE_REQUIRED = {"drives"}
_UNITS_KEYS = {"length", "angle"}
_JOINT_KEYS = {"a", "alpha", "d", "theta_offset", "q_min", "q_max", "qd_max"}
_JOINT_REQUIRED = {"a", "alpha", "d", "q_min", "q_max"}
_LINK_KEYS = {"mass", "com", "inertia"}
_PAYLOAD_KEYS = {"mass", "com", "inertia"}
_TRANSFORM_KEYS = {"xyz", "rpy"}
_DRIVE_KEYS = {"k_m", "eta", "J_m", "i_peak", "current_bandwidth", "encoder_counts",
               "gear_stiffness", "gear_damping", "J_extra", "i_rated"}
_DRIVE_REQUIRED = {"k_m", "eta", "J_m", "i_peak", "current_bandwidth", "encoder_counts"}
_FRICTION_KEYS = {"joint", "motor"}
_FRICTION_SET_KEYS = {"coulomb", "viscous", "static", "stribeck_velocity", "smoothing_velocity"}
_FRICTION_SET_REQUIRED = {"coulomb", "viscous"}


# ---------------------------------------------------------------------------- helpers
class _Ctx:
    """Where we are: the file, for messages, and its plausibility checker."""

    def __init__(self, file, accept_unusual=False):
        self.file = str(file)
        self.p = Plausibility(file, accept_unusual)

    def set_accept(self, doc, override):
        """``accept_unusual`` from the file (a bool) or the caller (wins when True)."""
        v = doc.get("accept_unusual", False) if isinstance(doc, dict) else False
        if not isinstance(v, bool):
            raise self.error("accept_unusual", v, "true or false (accept values that are "
                             "unusual for a real arm without a warning)")
        self.p.accept_unusual = bool(v or override)

    def error(self, key, value, expected):
        return ConfigError(self.file, key, value, expected)


def _units(ctx, doc):
    u = doc.get("units", {})
    check_table(ctx.file, u, "units", _UNITS_KEYS)
    length = u.get("length", "m")
    angle = u.get("angle", "rad")
    if length not in _LENGTH:
        raise ctx.error("units.length", length, f"one of {sorted(_LENGTH)}")
    if angle not in _ANGLE:
        raise ctx.error("units.angle", angle, f"one of {sorted(_ANGLE)}")
    return _LENGTH[length], _ANGLE[angle]


def _transform(ctx, doc, key, L, A) -> np.ndarray:
    T = np.eye(4)
    if key not in doc:
        return T
    t = doc[key]
    check_table(ctx.file, t, key, _TRANSFORM_KEYS)
    xyz = numbers(ctx.file, t, "xyz", key, 3, default=[0.0, 0.0, 0.0], scale=L)
    rpy = numbers(ctx.file, t, "rpy", key, 3, default=[0.0, 0.0, 0.0], scale=A)
    ctx.p.check(f"{key}.rpy", rpy, "angle_limit", shown=rpy / A, scale=A)
    T[:3, :3] = rpy_to_matrix(rpy)
    T[:3, 3] = xyz
    return T


def _inertia_tensor(ctx, key, six, raw) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = six
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if np.allclose(I, 0.0):
        return I
    ev = np.linalg.eigvalsh(I)
    tol = 1e-12 * max(1.0, float(np.max(np.abs(ev))))
    if ev[0] < -tol:
        raise ctx.error(key, raw, f"inertia tensor [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] about the COM "
                        f"is not positive semi-definite (eigenvalues {np.round(ev, 8).tolist()}); "
                        "check signs and units (kg m^2)")
    e = ev
    if e[0] + e[1] < e[2] * (1 - 1e-9) - tol:
        raise ctx.error(key, raw, "principal moments violate the triangle inequality "
                        f"(I1 + I2 >= I3; principal moments {np.round(e, 8).tolist()}); "
                        "no rigid body has this inertia")
    return I


def _inertial(ctx, t, path, L, *, allowed, mass_required=True) -> tuple:
    check_table(ctx.file, t, path, allowed, {"mass"} if mass_required else set())
    mass = scalar(ctx.file, t, "mass", path, default=0.0)
    if mass < 0:
        raise ctx.error(f"{path}.mass", t["mass"], "mass must be >= 0 kg")
    com = numbers(ctx.file, t, "com", path, 3, default=[0.0, 0.0, 0.0], scale=L)
    six = numbers(ctx.file, t, "inertia", path, 6, default=[0.0] * 6) if "inertia" in t else np.zeros(6)
    if "inertia" in t and len(t["inertia"]) != 6:  # pragma: no cover - caught by _array
        pass
    I = _inertia_tensor(ctx, f"{path}.inertia", six, t.get("inertia"))
    return mass, frozen_array(com), frozen_array(I)


def _payload(ctx, doc, L) -> Payload:
    if "payload" not in doc:
        return Payload()
    m, com, I = _inertial(ctx, doc["payload"], "payload", L, allowed=_PAYLOAD_KEYS)
    ctx.p.check("payload.mass", m, "payload_mass")
    ctx.p.check("payload.com", com, "length", shown=np.asarray(com) / L, scale=L)
    return Payload(m, com, I)


def _check_inertias(ctx, items, size):
    """Each ``(key, mass, I, raw)``: principal moments <= mass * size^2 (massless links: the
    arm's total mass; PUMA-style tables give a rotor-only link 1 inertia without mass)."""
    total = sum(m for _, m, _, _ in items)
    for key, m, I, raw in items:
        ctx.p.inertia(key, m, I, size, raw, mass_for_bound=total)


def _arm_size(lengths) -> float:
    """A generous radius [m] of the ball that holds every link about its COM: twice the sum of
    the arm's lengths (D-H a and d, tool offset, largest COM offset), at least 0.5 m."""
    return max(0.5, 2.0 * float(sum(abs(float(x)) for x in lengths)))


def _drives(ctx, doc, n) -> Drives:
    if "drives" not in doc:
        raise ctx.error("drives", None, "missing required table [drives]")
    t = doc["drives"]
    check_table(ctx.file, t, "drives", _DRIVE_KEYS, _DRIVE_REQUIRED)
    k_m = numbers(ctx.file, t, "k_m", "drives", n)
    for i, v in enumerate(k_m):
        if not v > 0:
            raise ctx.error(f"drives.k_m[{i}]", v, "torque constant must be > 0 N m/A")
    eta = numbers(ctx.file, t, "eta", "drives", n)
    for i, v in enumerate(eta):
        if v == 0 or v < 0:
            raise ctx.error(f"drives.eta[{i}]", v, "gear ratio must be > 0 (reverse a joint "
                            "with its D-H axis, not with a negative ratio)")
    d = Drives(
        k_m=k_m, eta=eta,
        J_m=numbers(ctx.file, t, "J_m", "drives", n, positive=True),
        i_peak=numbers(ctx.file, t, "i_peak", "drives", n, positive=True),
        current_bandwidth=numbers(ctx.file, t, "current_bandwidth", "drives", n, positive=True),
        encoder_counts=_counts(ctx, numbers(ctx.file, t, "encoder_counts", "drives", n, positive=True)),
        gear_stiffness=numbers(ctx.file, t, "gear_stiffness", "drives", n, default=math.inf,
                              allow_inf=True, positive=True),
        gear_damping=numbers(ctx.file, t, "gear_damping", "drives", n, default=0.0, nonneg=True),
        J_extra=numbers(ctx.file, t, "J_extra", "drives", n, default=0.0, nonneg=True),
        i_rated=numbers(ctx.file, t, "i_rated", "drives", n, positive=True) if "i_rated" in t else None,
    )
    for i in np.flatnonzero(d.i_rated > d.i_peak):
        ctx.p.warn(f"drives.i_rated[{i}]", float(d.i_rated[i]),
                   f"a rated current above the peak current i_peak[{i}] = {d.i_peak[i]:g} A")
    for key in ("k_m", "eta", "J_m", "i_peak", "current_bandwidth", "encoder_counts",
                "gear_stiffness", "gear_damping", "J_extra", "i_rated"):
        ctx.p.check(f"drives.{key}", getattr(d, key), key)
    return d


def _check_drive_speeds(ctx, drives, qd_max, A, key):
    """Motor speed ``eta * qd_max`` against what servo motors reach."""
    ctx.p.check(f"drives.eta * {key}", drives.eta * qd_max, "motor_speed")


def _check_friction(ctx, fj, fm, drives):
    for side, f in (("joint", fj), ("motor", fm)):
        path = f"friction.{side}"
        ctx.p.check(f"{path}.coulomb", f.coulomb, "friction_torque")
        ctx.p.check(f"{path}.static", f.static, "friction_torque")
        ctx.p.check(f"{path}.viscous", f.viscous, "viscous")
        ctx.p.check(f"{path}.stribeck_velocity", f.stribeck_velocity, "stribeck_velocity")
        ctx.p.check(f"{path}.smoothing_velocity", f.smoothing_velocity, "smoothing_velocity")
    # breakaway torque at the joint against the most the drive can deliver
    breakaway = np.maximum(fj.static, fj.coulomb) + drives.eta * np.maximum(fm.static, fm.coulomb)
    peak = drives.eta * drives.k_m * drives.i_peak
    for j in np.flatnonzero(breakaway >= peak):
        ctx.p.warn(f"friction.joint.static[{j}]", float(fj.static[j]),
                   f"the joint's breakaway friction {breakaway[j]:.4g} N m is at least the drive's "
                   f"peak torque eta k_m i_peak = {peak[j]:.4g} N m: the joint cannot start to move")


def _friction_set(ctx, t, path, n) -> Friction:
    check_table(ctx.file, t, path, _FRICTION_SET_KEYS, _FRICTION_SET_REQUIRED)
    fc = numbers(ctx.file, t, "coulomb", path, n, nonneg=True)
    fv = numbers(ctx.file, t, "viscous", path, n, nonneg=True)
    fs = numbers(ctx.file, t, "static", path, n, default=fc, nonneg=True)
    vs = numbers(ctx.file, t, "stribeck_velocity", path, n, default=1.0, positive=True)
    ve = scalar(ctx.file, t, "smoothing_velocity", path, default=1e-3, positive=True)
    return Friction(fc, fv, fs, vs, ve)


def _friction(ctx, doc, n):
    t = doc.get("friction", {})
    check_table(ctx.file, t, "friction", _FRICTION_KEYS)
    fj = _friction_set(ctx, t["joint"], "friction.joint", n) if "joint" in t else \
        Friction.zero(n)
    fm = _friction_set(ctx, t["motor"], "friction.motor", n) if "motor" in t else \
        Friction.zero(n)
    return fj, fm


def _check_limits(ctx, q_min, q_max, path):
    for i, (lo, hi) in enumerate(zip(q_min, q_max)):
        if not lo < hi:
            raise ctx.error(f"{path}[{i}].q_min" if path == "joints" else f"q_min[{i}]",
                            lo, f"q_min must be < q_max (q_max = {hi} rad); swap them")


def _counts(ctx, counts):
    for i, v in enumerate(counts):
        if not math.isfinite(v) or v != round(v) or v < 1:
            raise ctx.error(f"drives.encoder_counts[{i}]", v, "a whole number of counts per motor "
                            "revolution >= 1 (e.g. 131072 for a 17-bit encoder)")
    return counts


def _check_home(ctx, q_home, q_min, q_max, A):
    for i, (q, lo, hi) in enumerate(zip(q_home, q_min, q_max)):
        if not lo <= q <= hi:
            raise ctx.error(f"q_home[{i}]", q / A, "must lie within the joint limits "
                            f"[{lo / A:g}, {hi / A:g}] (file angle unit)")


# ---------------------------------------------------------------------------- robot TOML
def load_robot_toml(path: Path, accept_unusual: bool = False) -> Robot:
    ctx = _Ctx(path)
    doc = read_toml(path)
    check_table(ctx.file, doc, "", _ROBOT_KEYS, _ROBOT_REQUIRED)
    ctx.set_accept(doc, accept_unusual)
    name = doc["name"]
    if not isinstance(name, str) or not name:
        raise ctx.error("name", name, "expected a non-empty string")
    conv = doc["convention"]
    if conv not in ("mdh", "dh"):
        raise ctx.error("convention", conv, 'expected "mdh" (Craig, modified) or "dh" (standard)')
    L, A = _units(ctx, doc)
    joints_raw = doc["joints"]
    if not isinstance(joints_raw, list) or not joints_raw:
        raise ctx.error("joints", joints_raw, "expected one or more [[joints]] tables")
    n = len(joints_raw)
    joints = []
    for i, j in enumerate(joints_raw):
        p = f"joints[{i}]"
        check_table(ctx.file, j, p, _JOINT_KEYS, _JOINT_REQUIRED)
        row = DHJoint(
            a=scalar(ctx.file, j, "a", p, scale=L),
            alpha=scalar(ctx.file, j, "alpha", p, scale=A),
            d=scalar(ctx.file, j, "d", p, scale=L),
            theta_offset=scalar(ctx.file, j, "theta_offset", p, default=0.0, scale=A),
            q_min=scalar(ctx.file, j, "q_min", p, scale=A),
            q_max=scalar(ctx.file, j, "q_max", p, scale=A),
            qd_max=scalar(ctx.file, j, "qd_max", p, default=math.inf, positive=True, scale=A),
        )
        if not row.q_min < row.q_max:
            raise ctx.error(f"{p}.q_min", j["q_min"],
                            f"q_min must be < q_max ({j['q_max']}); swap them")
        for key in ("a", "d"):
            ctx.p.check(f"{p}.{key}", getattr(row, key), "length", shown=j[key], scale=L)
        for key in ("q_min", "q_max", "alpha", "theta_offset"):
            if key in j:
                ctx.p.check(f"{p}.{key}", getattr(row, key), "angle_limit", shown=j[key],
                            scale=A)
        if "qd_max" in j:
            ctx.p.check(f"{p}.qd_max", row.qd_max, "qd_max", shown=j["qd_max"], scale=A)
        joints.append(row)
    links_raw = doc["links"]
    if not isinstance(links_raw, list) or len(links_raw) != n:
        raise ctx.error("links", f"{len(links_raw) if isinstance(links_raw, list) else links_raw}"
                        " [[links]] tables", f"expected {n} [[links]] tables, one per joint")
    links = []
    for i, t in enumerate(links_raw):
        m, com, I = _inertial(ctx, t, f"links[{i}]", L, allowed=_LINK_KEYS)
        ctx.p.check(f"links[{i}].mass", m, "link_mass")
        ctx.p.check(f"links[{i}].com", com, "length", shown=np.asarray(com) / L, scale=L)
        links.append(LinkInertia(m, com, I))
    base = _transform(ctx, doc, "base", L, A)
    tool = _transform(ctx, doc, "tool", L, A)
    ctx.p.check("base.xyz", base[:3, 3], "base_offset", shown=base[:3, 3] / L, scale=L)
    ctx.p.check("tool.xyz", tool[:3, 3], "length", shown=tool[:3, 3] / L, scale=L)
    kin = KinematicDescription(conv, tuple(joints), frozen_array(base), frozen_array(tool))
    payload = _payload(ctx, doc, L)
    size = _arm_size([x for r in joints for x in (r.a, r.d)] + [np.linalg.norm(tool[:3, 3])]
                     + [max(float(np.linalg.norm(l.com)) for l in links)])
    _check_inertias(ctx, [(f"links[{i}].inertia", l.mass, l.inertia, links_raw[i].get("inertia"))
                          for i, l in enumerate(links)]
                    + [("payload.inertia", payload.mass, payload.inertia,
                        doc.get("payload", {}).get("inertia"))], size)
    q_min = np.array([j.q_min for j in joints])
    q_max = np.array([j.q_max for j in joints])
    qd_max = np.array([j.qd_max for j in joints])
    q_home = numbers(ctx.file, doc, "q_home", "", n, default=np.clip(0.0, q_min, q_max), scale=A) \
        if "q_home" in doc else np.clip(np.zeros(n), q_min, q_max)
    _check_home(ctx, q_home, q_min, q_max, A)
    drives = _drives(ctx, doc, n)
    _check_drive_speeds(ctx, drives, qd_max, A, "qd_max")
    fj, fm = _friction(ctx, doc, n)
    _check_friction(ctx, fj, fm, drives)
    model = build_dh_model(name, kin, links)
    flange = model.frames[model.getFrameId(FLANGE_FRAME)]
    return Robot(name=name, source=str(path), link_model=model, payload=payload,
                 flange_joint=flange.parentJoint, flange_placement=flange.placement,
                 tool_frame=TOOL_FRAME, drives=drives, friction_joint=fj, friction_motor=fm,
                 q_home=q_home, q_min=q_min, q_max=q_max, qd_max=qd_max,
                 kinematics=kin, links=tuple(links))
