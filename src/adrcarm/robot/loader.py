"""Read robot description files (TOML, URDF + drive TOML) and validate them.

Every mistake in a file becomes one :class:`~adrcarm.errors.ConfigError` that names the file, the
key, the value and the fix. The format is documented in ``docs/robot-files.md``.
"""

from __future__ import annotations

import difflib
import math
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import ConfigError
from .._infra.toml import check_regular_file, read_toml
from .description import (DHJoint, Drives, Friction, KinematicDescription, LinkInertia, Payload,
                          frozen_array)
from .build import FLANGE_FRAME, TOOL_FRAME, build_dh_model, rpy_to_matrix
from .plausibility import Plausibility
from .robot import Robot

__all__ = ["load_robot", "builtin_robots", "read_toml"]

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
               "gear_stiffness", "gear_damping"}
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


def _check_table(ctx: _Ctx, table, path: str, allowed: set, required: set = frozenset()):
    if not isinstance(table, dict):
        raise ctx.error(path or "<file>", table, "expected a table ([...] section)")
    for key in table:
        if key not in allowed:
            full = f"{path}.{key}" if path else key
            close = difflib.get_close_matches(key, sorted(allowed), n=1, cutoff=0.5)
            hint = f"did you mean '{close[0]}'? " if close else ""
            raise ctx.error(full, table[key],
                            f"unknown key; {hint}valid keys here: {', '.join(sorted(allowed))}")
    for key in sorted(required):
        if key not in table:
            full = f"{path}.{key}" if path else key
            raise ctx.error(full, None, "missing required key; add it (see docs/robot-files.md)")


def _number(ctx, key, value, *, allow_inf=False) -> float:
    if isinstance(value, str) and allow_inf and value.strip().lower() in ("inf", "+inf",
                                                                          "infinity"):
        return math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.error(key, value, "expected a number" + (' (or "inf")' if allow_inf else ""))
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise ctx.error(key, value, "expected a finite number")
    return v


def _array(ctx, table, key, path, n, *, default=None, allow_inf=False, positive=False,
           nonneg=False, scale=1.0) -> np.ndarray:
    full = f"{path}.{key}" if path else key
    if key not in table:
        if default is None:
            raise ctx.error(full, None, f"missing required key; give {n} numbers")
        return np.broadcast_to(np.asarray(default, dtype=float), (n,)).copy()
    value = table[key]
    if not isinstance(value, list):
        raise ctx.error(full, value, f"expected an array of {n} numbers")
    if len(value) != n:
        raise ctx.error(full, value, f"expected an array of {n} numbers (one per "
                        f"{'component' if n == 3 else 'joint'}), got {len(value)}")
    out = np.array([_number(ctx, f"{full}[{i}]", v, allow_inf=allow_inf)
                    for i, v in enumerate(value)])
    for i, v in enumerate(out):
        if positive and not v > 0:
            raise ctx.error(f"{full}[{i}]", value[i], "must be > 0")
        if nonneg and v < 0:
            raise ctx.error(f"{full}[{i}]", value[i], "must be >= 0")
    return out * scale


def _scalar(ctx, table, key, path, *, default=None, positive=False, nonneg=False,
            scale=1.0) -> float:
    full = f"{path}.{key}" if path else key
    if key not in table:
        if default is None:
            raise ctx.error(full, None, "missing required key; give a number")
        return float(default)
    v = _number(ctx, full, table[key])
    if positive and not v > 0:
        raise ctx.error(full, table[key], "must be > 0")
    if nonneg and v < 0:
        raise ctx.error(full, table[key], "must be >= 0")
    return v * scale


def _units(ctx, doc):
    u = doc.get("units", {})
    _check_table(ctx, u, "units", _UNITS_KEYS)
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
    _check_table(ctx, t, key, _TRANSFORM_KEYS)
    xyz = _array(ctx, t, "xyz", key, 3, default=[0.0, 0.0, 0.0], scale=L)
    rpy = _array(ctx, t, "rpy", key, 3, default=[0.0, 0.0, 0.0], scale=A)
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
    _check_table(ctx, t, path, allowed, {"mass"} if mass_required else set())
    mass = _scalar(ctx, t, "mass", path, default=0.0)
    if mass < 0:
        raise ctx.error(f"{path}.mass", t["mass"], "mass must be >= 0 kg")
    com = _array(ctx, t, "com", path, 3, default=[0.0, 0.0, 0.0], scale=L)
    six = _array(ctx, t, "inertia", path, 6, default=[0.0] * 6) if "inertia" in t else np.zeros(6)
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
    _check_table(ctx, t, "drives", _DRIVE_KEYS, _DRIVE_REQUIRED)
    k_m = _array(ctx, t, "k_m", "drives", n)
    for i, v in enumerate(k_m):
        if not v > 0:
            raise ctx.error(f"drives.k_m[{i}]", v, "torque constant must be > 0 N m/A")
    eta = _array(ctx, t, "eta", "drives", n)
    for i, v in enumerate(eta):
        if v == 0 or v < 0:
            raise ctx.error(f"drives.eta[{i}]", v, "gear ratio must be > 0 (reverse a joint "
                            "with its D-H axis, not with a negative ratio)")
    d = Drives(
        k_m=k_m, eta=eta,
        J_m=_array(ctx, t, "J_m", "drives", n, positive=True),
        i_peak=_array(ctx, t, "i_peak", "drives", n, positive=True),
        current_bandwidth=_array(ctx, t, "current_bandwidth", "drives", n, positive=True),
        encoder_counts=_counts(ctx, _array(ctx, t, "encoder_counts", "drives", n, positive=True)),
        gear_stiffness=_array(ctx, t, "gear_stiffness", "drives", n, default=math.inf,
                              allow_inf=True, positive=True),
        gear_damping=_array(ctx, t, "gear_damping", "drives", n, default=0.0, nonneg=True),
    )
    for key in ("k_m", "eta", "J_m", "i_peak", "current_bandwidth", "encoder_counts",
                "gear_stiffness", "gear_damping"):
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
    _check_table(ctx, t, path, _FRICTION_SET_KEYS, _FRICTION_SET_REQUIRED)
    fc = _array(ctx, t, "coulomb", path, n, nonneg=True)
    fv = _array(ctx, t, "viscous", path, n, nonneg=True)
    fs = _array(ctx, t, "static", path, n, default=fc, nonneg=True)
    vs = _array(ctx, t, "stribeck_velocity", path, n, default=1.0, positive=True)
    ve = _scalar(ctx, t, "smoothing_velocity", path, default=1e-3, positive=True)
    return Friction(fc, fv, fs, vs, ve)


def _friction(ctx, doc, n):
    t = doc.get("friction", {})
    _check_table(ctx, t, "friction", _FRICTION_KEYS)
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
def _load_robot_toml(path: Path, accept_unusual: bool = False) -> Robot:
    ctx = _Ctx(path)
    doc = read_toml(path)
    _check_table(ctx, doc, "", _ROBOT_KEYS, _ROBOT_REQUIRED)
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
        _check_table(ctx, j, p, _JOINT_KEYS, _JOINT_REQUIRED)
        row = DHJoint(
            a=_scalar(ctx, j, "a", p, scale=L),
            alpha=_scalar(ctx, j, "alpha", p, scale=A),
            d=_scalar(ctx, j, "d", p, scale=L),
            theta_offset=_scalar(ctx, j, "theta_offset", p, default=0.0, scale=A),
            q_min=_scalar(ctx, j, "q_min", p, scale=A),
            q_max=_scalar(ctx, j, "q_max", p, scale=A),
            qd_max=_scalar(ctx, j, "qd_max", p, default=math.inf, positive=True, scale=A),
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
    q_home = _array(ctx, doc, "q_home", "", n, default=np.clip(0.0, q_min, q_max), scale=A) \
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


# ---------------------------------------------------------------------------- URDF
def _read_urdf_model(path: Path) -> pin.Model:
    """Parse a URDF with Pinocchio after checking it is a readable regular UTF-8 file."""
    check_regular_file(path, "URDF file")
    try:
        with open(path, "rb") as fh:
            raw = fh.read(64 * 1024 * 1024 + 1)
    except OSError as exc:
        raise ConfigError(path, "<file>", str(path), f"a readable file ({exc.strerror or exc}); "
                          "check its permissions") from None
    if len(raw) > 64 * 1024 * 1024:
        raise ConfigError(path, "<file>", "more than 64 MiB", "a URDF of at most 64 MiB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(path, "<encoding>", f"byte 0x{raw[exc.start]:02x} at offset {exc.start}",
                          "a UTF-8 XML file (this is binary data or another encoding)") from None
    if "<robot" not in text:
        raise ConfigError(path, "<urdf>", text[:60], "a URDF: an XML file with a <robot> element")
    _check_urdf_numbers(path, text)
    try:
        model = pin.buildModelFromXML(text)
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError on bad XML
        raise ConfigError(path, "<urdf>", str(exc).splitlines()[0] if str(exc) else repr(exc),
                          "the URDF does not parse; fix the XML") from None
    return model


#: URDF attributes that hold numbers: urdfdom reports a bad one on stderr and then builds the
#: robot without that element (a link without its inertia), so they are checked here first.
_URDF_NUMBERS = {"mass": ("value",), "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
                 "origin": ("xyz", "rpy"), "axis": ("xyz",),
                 "limit": ("lower", "upper", "velocity", "effort")}


def _check_urdf_numbers(path, text):
    """Every numeric attribute of the URDF parses as finite numbers (ElementTree, stdlib)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ConfigError(path, "<urdf>", str(exc), "well-formed XML; fix the file") from None
    if root.tag != "robot":
        raise ConfigError(path, "<urdf>", f"<{root.tag}>", "a URDF whose root element is <robot>")
    for top in root:
        owner = f"<{top.tag} name='{top.get('name')}'>"
        for el in top.iter():
            attrs = _URDF_NUMBERS.get(el.tag)
            if attrs is None:
                continue
            for a in attrs:
                raw = el.get(a)
                if raw is None:
                    continue
                try:
                    vals = [float(x) for x in raw.split()]
                except ValueError:
                    vals = None
                n_expected = 3 if a in ("xyz", "rpy") else 1
                if vals is None or len(vals) != n_expected or not all(map(math.isfinite, vals)):
                    raise ConfigError(path, f"{owner}/{el.tag}@{a}", raw,
                                      f"{n_expected} finite number{'s' if n_expected > 1 else ''}")


def _load_urdf(path: Path, drives_path, accept_unusual: bool = False) -> Robot:
    check_regular_file(path, "URDF file")
    if drives_path is None:
        drives_path = path.with_name(path.stem + ".drives.toml")
        if not drives_path.exists():
            raise ConfigError(path, "drives", str(drives_path),
                              "a URDF needs drive data: put <stem>.drives.toml beside it or pass "
                              "drives='path.toml'")
    if not isinstance(drives_path, (str, Path)):
        import os

        if not isinstance(drives_path, os.PathLike):
            raise ConfigError(path, "drives", repr(drives_path), "the path of the drive TOML")
    drives_path = Path(drives_path)
    model = _read_urdf_model(path)
    ctx = _Ctx(drives_path)
    doc = read_toml(drives_path)
    _check_table(ctx, doc, "", _DRIVES_FILE_KEYS, _DRIVES_FILE_REQUIRED)
    ctx.set_accept(doc, accept_unusual)
    model = _lock_joints(ctx, model, doc.get("locked_joints", []))
    if model.nv == 0:
        raise ConfigError(path, "joint", "no movable joints",
                          "a URDF with at least one revolute or prismatic joint (fixed joints "
                          "are merged into their parent link)")
    for j in model.joints[1:]:
        if j.nq != 1 or j.nv != 1:
            raise ConfigError(path, "joint", j.shortname(),
                              "only 1-DoF revolute/prismatic joints are supported")
    _check_urdf_inertias(ctx, path, model)
    n = model.nv
    L, A = _units(ctx, doc)
    name = doc.get("name", model.name or path.stem)
    tool_frame = doc.get("tool_frame", model.frames[len(model.frames) - 1].name)
    if not isinstance(tool_frame, str) or not model.existFrame(tool_frame):
        names = [f.name for f in model.frames]
        close = difflib.get_close_matches(str(tool_frame), names, n=1)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise ctx.error("tool_frame", tool_frame, f"not a frame of {path.name}; {hint}"
                        f"frames: {', '.join(names)}")
    parent_frame = model.frames[model.getFrameId(tool_frame)]
    jid = parent_frame.parentJoint
    # a copy: the frame's placement is a view into model.frames, which addFrame below reallocates
    # (the view then reads freed memory: garbage or NaN in the payload's inertia)
    flange_placement = pin.SE3(parent_frame.placement)
    T_tool = _transform(ctx, doc, "tool", L, A)
    model.addFrame(pin.Frame(TOOL_FRAME, jid, flange_placement * pin.SE3(T_tool),
                             pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame(FLANGE_FRAME, jid, flange_placement, pin.FrameType.OP_FRAME))
    q_min = _array(ctx, doc, "q_min", "", n, scale=A) if "q_min" in doc else \
        np.array(model.lowerPositionLimit)
    q_max = _array(ctx, doc, "q_max", "", n, scale=A) if "q_max" in doc else \
        np.array(model.upperPositionLimit)
    qd_max = _array(ctx, doc, "qd_max", "", n, positive=True, scale=A) if "qd_max" in doc else \
        np.array(model.velocityLimit)
    _check_limits(ctx, q_min, q_max, "")
    for key, arr in (("q_min", q_min), ("q_max", q_max)):
        ctx.p.check(key, arr, "angle_limit", shown=arr / A, scale=A)
    ctx.p.check("qd_max", qd_max, "qd_max", shown=qd_max / A, scale=A)
    ctx.p.check("tool.xyz", T_tool[:3, 3], "length", shown=T_tool[:3, 3] / L, scale=L)
    q_home = _array(ctx, doc, "q_home", "", n, scale=A) if "q_home" in doc else \
        np.clip(np.zeros(n), q_min, q_max)
    _check_home(ctx, q_home, q_min, q_max, A)
    payload = _payload(ctx, doc, L)
    size = _urdf_size(model, T_tool)
    total = sum(float(I.mass) for I in model.inertias[1:])
    ctx.p.inertia("payload.inertia", payload.mass, payload.inertia, size,
                  doc.get("payload", {}).get("inertia"), mass_for_bound=total + payload.mass)
    drives = _drives(ctx, doc, n)
    _check_drive_speeds(ctx, drives, qd_max, A, "qd_max")
    fj, fm = _friction(ctx, doc, n)
    _check_friction(ctx, fj, fm, drives)
    return Robot(name=name, source=str(path), link_model=model, payload=payload,
                 flange_joint=jid, flange_placement=flange_placement, tool_frame=TOOL_FRAME,
                 drives=drives, friction_joint=fj, friction_motor=fm, q_home=q_home,
                 q_min=q_min, q_max=q_max, qd_max=qd_max)


def _urdf_size(model, T_tool) -> float:
    lengths = [float(np.linalg.norm(p.translation)) for p in model.jointPlacements[1:]]
    lengths += [float(np.linalg.norm(I.lever)) for I in model.inertias[1:]]
    return _arm_size(lengths + [float(np.linalg.norm(T_tool[:3, 3]))])


def _check_urdf_inertias(ctx, path, model):
    """Masses, COM offsets and inertias of the URDF's links (in the URDF, named by joint)."""
    pl = Plausibility(path, ctx.p.accept_unusual)
    size = _urdf_size(model, np.eye(4))
    total = sum(float(I.mass) for I in model.inertias[1:])
    for jid in range(1, model.njoints):
        I = model.inertias[jid]
        key = f"<inertial of the links moved by joint {model.names[jid]}>"
        m = float(I.mass)
        if not (math.isfinite(m) and np.all(np.isfinite(I.inertia)) and np.all(np.isfinite(I.lever))):
            raise ConfigError(path, key, m, "finite mass, COM and inertia")
        pl.check(f"{key}.mass", m, "link_mass")
        pl.check(f"{key}.com", np.asarray(I.lever), "length")
        Ic = np.asarray(I.inertia)
        ev = np.linalg.eigvalsh(0.5 * (Ic + Ic.T))
        if ev[0] < -1e-12 * max(1.0, abs(ev[-1])):
            raise ConfigError(path, f"{key}.inertia", np.round(ev, 8).tolist(),
                              "a positive semi-definite inertia about the COM (these principal "
                              "moments are not); check the signs of ixy, ixz, iyz")
        if ev[0] + ev[1] < ev[2] * (1 - 1e-9) - 1e-12 * max(1.0, abs(ev[-1])):
            raise ConfigError(path, f"{key}.inertia", np.round(ev, 8).tolist(),
                              "principal moments that satisfy the triangle inequality I1 + I2 >= "
                              "I3 (no rigid body has these)")
        pl.inertia(f"{key}.inertia", m, Ic, size, mass_for_bound=total)


def _lock_joints(ctx, model, names):
    """The model with the joints ``names`` locked at 0 (a gripper's fingers: the arm alone)."""
    if not names:
        return model
    if not (isinstance(names, list) and all(isinstance(x, str) for x in names)):
        raise ctx.error("locked_joints", names, "a list of joint names of the URDF")
    ids = []
    for name in names:
        if not model.existJointName(name):
            known = [str(x) for x in model.names[1:]]
            close = difflib.get_close_matches(name, known, n=1)
            hint = f"did you mean '{close[0]}'? " if close else ""
            raise ctx.error("locked_joints", name, f"not a joint of the URDF; {hint}joints: {', '.join(known)}")
        ids.append(model.getJointId(name))
    return pin.buildReducedModel(model, ids, pin.neutral(model))


def example_robot_data_file(rel: str) -> Path:
    """A file of the example-robot-data package (``robots/<rel>``), wherever pip put it."""
    import importlib.metadata as md

    try:
        for f in md.files("example-robot-data") or []:
            if str(f).replace("\\", "/").endswith("example-robot-data/robots/" + rel):
                return Path(str(f.locate())).resolve()
    except md.PackageNotFoundError:
        pass
    raise ConfigError("example-robot-data", "urdf", rel, "a URDF of the example-robot-data package "
                      "(pip install example-robot-data)")


# ---------------------------------------------------------------------------- entry point
def builtin_robots() -> dict:
    """Names and paths of the built-in robot files: ``jr605``, ``data/robots/*.toml``, and the
    URDF robots whose ``data/robots/<name>.drives.toml`` names a URDF (``urdf = "..."``)."""
    data = resources.files("adrcarm") / "data"
    out = {}
    jr = data / "jr605.toml"
    if jr.is_file():
        out["jr605"] = Path(str(jr))
    robots = data / "robots"
    if robots.is_dir():
        for f in robots.iterdir():
            if f.name.endswith(".toml"):
                out[f.name[:-len(".drives.toml")] if f.name.endswith(".drives.toml") else f.name[:-5]] = Path(str(f))
    return out


def _builtin_urdf(drives: Path, accept_unusual: bool = False) -> Robot:
    """A built-in URDF robot: its drives file names the URDF, in example-robot-data or beside it."""
    doc = read_toml(drives)
    rel = doc.get("urdf")
    if not isinstance(rel, str):
        raise ConfigError(drives, "urdf", rel, "the URDF of this drives file, e.g. "
                          "'example-robot-data:ur_description/urdf/ur5_robot.urdf'")
    pkg, _, sub = rel.partition(":")
    urdf = example_robot_data_file(sub) if pkg == "example-robot-data" and sub else drives.parent / rel
    return _load_urdf(urdf, drives, accept_unusual)


def load_robot(name_or_path, *, drives=None, accept_unusual: bool = False) -> Robot:
    """Load a robot.

    Parameters
    ----------
    name_or_path : str or path-like
        ``"jr605"`` (built in), a robot ``.toml`` file, or a ``.urdf`` file.
    drives : str or path-like, optional
        Drive TOML of a URDF robot (default: ``<stem>.drives.toml`` beside the URDF). Refused
        for a TOML or built-in robot, whose drive data is in the robot file itself.
    accept_unusual : bool
        Load values outside the *soft* plausibility band (unusual for a real arm but possible)
        without a :class:`~adrcarm.errors.PlausibilityWarning`; the same as
        ``accept_unusual = true`` in the file. Values outside the hard band are always refused
        (:mod:`adrcarm.robot.plausibility`, docs/robot-files.md).

    Returns
    -------
    Robot

    Raises
    ------
    ConfigError
        Unknown name, missing or unreadable file, a file that is not a regular file (FIFO,
        device), anything wrong or physically implausible in the files.
    """
    if not isinstance(name_or_path, (str, Path)) or isinstance(name_or_path, bool):
        import os

        if not isinstance(name_or_path, os.PathLike):
            raise ConfigError("<load_robot>", "name_or_path", repr(name_or_path),
                              "a built-in robot name (e.g. 'jr605') or a .toml/.urdf path")
    if not isinstance(accept_unusual, bool):
        raise ConfigError("<load_robot>", "accept_unusual", repr(accept_unusual), "True or False")
    s = str(name_or_path)
    p = Path(s)
    if p.suffix.lower() == ".urdf":
        return _load_urdf(p, drives, accept_unusual)
    if drives is not None:
        raise ConfigError(s, "drives", str(drives),
                          "no drive file: a TOML robot carries its drive data in its own "
                          "[drives] table; drives= (--drives) is for a URDF robot only")
    if p.suffix.lower() == ".toml":
        check_regular_file(p, "robot file")
        return _load_robot_toml(p, accept_unusual)
    known = builtin_robots()
    if s in known:
        if known[s].name.endswith(".drives.toml"):
            return _builtin_urdf(known[s], accept_unusual)
        return _load_robot_toml(known[s], accept_unusual)
    close = difflib.get_close_matches(s, sorted(known), n=1, cutoff=0.4)
    hint = f"did you mean '{close[0]}'? " if close else ""
    raise ConfigError("<built-in robots>", "name", s,
                      f"unknown robot; {hint}built-in: {', '.join(sorted(known))}; or give a "
                      ".toml or .urdf path")
