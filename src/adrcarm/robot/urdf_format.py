"""The URDF robot format: a URDF (kinematics, links) with a drive TOML beside it
(``<stem>.drives.toml``: drives, friction, limits, tool), checked as strictly as a robot TOML."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._infra.schema import check_table, did_you_mean, numbers
from ..errors import ConfigError
from .._infra.toml import check_regular_file, read_toml
from .build import FLANGE_FRAME, TOOL_FRAME
from .plausibility import Plausibility
from .robot import Robot
from .toml_format import (_DRIVES_FILE_KEYS, _DRIVES_FILE_REQUIRED, _arm_size, _check_drive_speeds,
                          _check_friction, _check_home, _check_limits, _Ctx, _drives, _friction,
                          _payload, _transform, _units)

__all__ = ["load_urdf", "load_builtin_urdf", "example_robot_data_file"]


def _read_urdf_model(path: Path):
    """Parse a URDF with Pinocchio after checking it is a readable regular UTF-8 file; returns the
    model and the XML tree (ElementTree), which the joint checks read as the file wrote it."""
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
    root = _check_urdf_numbers(path, text)
    try:
        model = pin.buildModelFromXML(text)
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError on bad XML
        raise ConfigError(path, "<urdf>", str(exc).splitlines()[0] if str(exc) else repr(exc),
                          "the URDF does not parse; fix the XML") from None
    return model, root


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
    return root


def load_urdf(path: Path, drives_path, accept_unusual: bool = False) -> Robot:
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
    model, root = _read_urdf_model(path)
    ctx = _Ctx(drives_path)
    doc = read_toml(drives_path)
    check_table(ctx.file, doc, "", _DRIVES_FILE_KEYS, _DRIVES_FILE_REQUIRED)
    ctx.set_accept(doc, accept_unusual)
    locked = doc.get("locked_joints", [])
    model = _lock_joints(ctx, model, locked)
    _check_urdf_joints(path, root, set(locked), ctx.p.accept_unusual)
    if model.nv == 0:
        raise ConfigError(path, "joint", "no movable joints",
                          "a URDF with at least one revolute joint (fixed joints are merged "
                          "into their parent link)")
    for j in model.joints[1:]:
        if j.nq != 1 or j.nv != 1:
            raise ConfigError(path, "joint", j.shortname(),
                              "only 1-DoF revolute joints are supported")
    _check_urdf_inertias(ctx, path, model)
    n = model.nv
    L, A = _units(ctx, doc)
    name = doc.get("name", model.name or path.stem)
    if not isinstance(name, str) or not name:
        raise ctx.error("name", name, "a non-empty string, the robot's name")
    tool_frame = doc.get("tool_frame", model.frames[len(model.frames) - 1].name)
    if not isinstance(tool_frame, str) or not model.existFrame(tool_frame):
        names = [f.name for f in model.frames]
        hint = did_you_mean(tool_frame, names)
        raise ctx.error("tool_frame", tool_frame, f"not a frame of {path.name}; {hint}"
                        f"frames: {', '.join(names)}")
    parent_frame = model.frames[model.getFrameId(tool_frame)]
    jid = parent_frame.parentJoint
    _check_tool_chain(ctx, model, tool_frame, jid)
    # a copy: the frame's placement is a view into model.frames, which addFrame below reallocates
    # (the view then reads freed memory: garbage or NaN in the payload's inertia)
    flange_placement = pin.SE3(parent_frame.placement)
    T_tool = _transform(ctx, doc, "tool", L, A)
    model.addFrame(pin.Frame(TOOL_FRAME, jid, flange_placement * pin.SE3(T_tool),
                             pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame(FLANGE_FRAME, jid, flange_placement, pin.FrameType.OP_FRAME))
    q_min = numbers(ctx.file, doc, "q_min", "", n, scale=A) if "q_min" in doc else \
        np.array(model.lowerPositionLimit)
    q_max = numbers(ctx.file, doc, "q_max", "", n, scale=A) if "q_max" in doc else \
        np.array(model.upperPositionLimit)
    qd_max = numbers(ctx.file, doc, "qd_max", "", n, positive=True, scale=A) if "qd_max" in doc else \
        np.array(model.velocityLimit)
    _check_limits(ctx, q_min, q_max, "")
    for key, arr in (("q_min", q_min), ("q_max", q_max)):
        ctx.p.check(key, arr, "angle_limit", shown=arr / A, scale=A)
    ctx.p.check("qd_max", qd_max, "qd_max", shown=qd_max / A, scale=A)
    ctx.p.check("tool.xyz", T_tool[:3, 3], "length", shown=T_tool[:3, 3] / L, scale=L)
    q_home = numbers(ctx.file, doc, "q_home", "", n, scale=A) if "q_home" in doc else \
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


#: joint types of a URDF that the model represents as the file says
_JOINT_TYPES = ("revolute", "fixed")


def _joint_key(el) -> str:
    return f"<joint name='{el.get('name')}'>"


def _check_urdf_joints(path, root, locked: set, accept_unusual: bool) -> None:
    """Each joint of the URDF that moves (not locked by the drive file) as adrcarm models it: a
    revolute joint with an axis that has a direction, no mimic, a placement within the bands of a
    robot file's lengths and limits that are limits (lower < upper, a speed > 0, an effort within
    the band of joint torques). Read from the XML as the file wrote it: Pinocchio builds a zero
    axis, a mimic joint or a prismatic joint into a 1-DoF joint like any other."""
    pl = Plausibility(path, accept_unusual)
    children = {c.get("link") for c in root.iter("child")}
    for el in root.findall("joint"):
        name, key, kind = el.get("name"), _joint_key(el), el.get("type")
        origin = el.find("origin")
        if origin is not None and origin.get("xyz") is not None:
            parent = el.find("parent")
            at_root = parent is not None and parent.get("link") not in children
            pl.check(f"{key}/origin@xyz", [float(x) for x in origin.get("xyz").split()],
                     "base_offset" if at_root else "length")
        if name in locked or kind == "fixed":
            continue
        if kind not in _JOINT_TYPES:
            raise ConfigError(path, f"{key}@type", kind,
                              "a revolute joint (or fixed, or one the drive file's locked_joints "
                              "holds): adrcarm's drives, limits and units are those of revolute "
                              "joints; a continuous joint needs limits (make it revolute with "
                              "lower/upper), a prismatic, planar or floating one has no model here")
        if el.find("mimic") is not None:
            raise ConfigError(path, f"{key}/mimic", el.find("mimic").get("joint"),
                              "a joint of its own: adrcarm drives every joint with its own motor "
                              "(a mimic joint would move freely); lock it with locked_joints")
        axis = el.find("axis")
        if axis is not None and axis.get("xyz") is not None:
            a = np.array([float(x) for x in axis.get("xyz").split()])
            if not np.linalg.norm(a) > 1e-6:
                raise ConfigError(path, f"{key}/axis@xyz", axis.get("xyz"),
                                  "a direction (a vector of length > 1e-6, normalised by the "
                                  "reader; e.g. '0 0 1')")
        limit = el.find("limit")
        lo = float(limit.get("lower", 0.0)) if limit is not None else 0.0
        hi = float(limit.get("upper", 0.0)) if limit is not None else 0.0
        if not lo < hi:
            raise ConfigError(path, f"{key}/limit@lower", lo, f"a lower limit below the upper one "
                              f"({hi} rad); give <limit lower=... upper=...> (or q_min/q_max in "
                              "the drive file)")
        for attr in ("lower", "upper"):
            pl.check(f"{key}/limit@{attr}", lo if attr == "lower" else hi, "angle_limit")
        v = float(limit.get("velocity", 0.0))
        if not v > 0:
            raise ConfigError(path, f"{key}/limit@velocity", v, "a joint speed > 0 rad/s (the most "
                              "the joint turns; or qd_max in the drive file)")
        pl.check(f"{key}/limit@velocity", v, "qd_max")
        pl.check(f"{key}/limit@effort", float(limit.get("effort", 0.0)), "joint_torque")


def _check_tool_chain(ctx, model, tool_frame, jid) -> None:
    """The tool frame moves with every movable joint: it hangs below the last joint of one chain
    from the base (a tool on the base, or on a branch that some joint does not move, makes the
    controller drive joints the path does not depend on)."""
    moved_by = set(int(j) for j in model.supports[jid]) - {0}
    idle = [str(model.names[j]) for j in range(1, model.njoints) if j not in moved_by]
    if idle:
        where = "the base" if jid == 0 else f"the links moved by joint {model.names[jid]}"
        raise ctx.error("tool_frame", tool_frame, f"a frame every movable joint moves; {tool_frame!r} "
                        f"is on {where}, which joint(s) {', '.join(idle)} do not move (lock them "
                        "with locked_joints, or name a frame at the end of the chain)")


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
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise ctx.error("locked_joints", dup[0], "each joint named once")
    for name in names:
        if not model.existJointName(name):
            known = [str(x) for x in model.names[1:]]
            hint = did_you_mean(name, known)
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


def load_builtin_urdf(drives: Path, accept_unusual: bool = False) -> Robot:
    """A built-in URDF robot: its drives file names the URDF, in example-robot-data or beside it."""
    doc = read_toml(drives)
    rel = doc.get("urdf")
    if not isinstance(rel, str):
        raise ConfigError(drives, "urdf", rel, "the URDF of this drives file, e.g. "
                          "'example-robot-data:ur_description/urdf/ur5_robot.urdf'")
    pkg, _, sub = rel.partition(":")
    urdf = example_robot_data_file(sub) if pkg == "example-robot-data" and sub else drives.parent / rel
    return load_urdf(urdf, drives, accept_unusual)
