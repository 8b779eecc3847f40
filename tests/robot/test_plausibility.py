"""Physical plausibility of robot files, and files that are not what a TOML reader expects."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
import warnings

import numpy as np
import pytest
import tomli_w

from adrcarm import load_robot
from adrcarm.errors import ConfigError, PlausibilityWarning
from adrcarm.robot.plausibility import BOUNDS, inertia_size_bound
from adrcarm._infra.toml import MAX_NESTING, read_toml
from _rbt_util import DATA, JR605_TOML, ur5_urdf

DOC = tomllib.loads(JR605_TOML.read_text())


def _write(tmp_path, doc, name="r.toml"):
    p = tmp_path / name
    p.write_bytes(tomli_w.dumps(doc).encode())
    return p


def _with(path, value, doc=DOC):
    import copy

    d = copy.deepcopy(doc)
    t = d
    for k in path[:-1]:
        t = t[k]
    t[path[-1]] = value
    return d


def test_shipped_robots_load_without_warnings(ur5):
    # ur5: the UR5 URDF + drive file fixture, loaded in conftest; here the D-H copy of the JR605
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlausibilityWarning)
        load_robot("jr605")
        load_robot(DATA / "jr605_dh.toml")
        load_robot(ur5_urdf(), drives=DATA / "ur5.drives.toml")


@pytest.mark.parametrize("path, value, key, what", [
    (("links", 1, "mass"), 1e30, "links[1].mass", "a value in [0, 2e+04] kg"),
    (("payload", "mass"), 1e6, "payload.mass", "a value in [0, 1e+04] kg"),
    (("joints", 2, "a"), 1e300, "joints[2].a", "|x| <= 2e+04"),          # file unit mm
    (("drives", "encoder_counts", 0), 1e300, "drives.encoder_counts[0]", "a value in [4, 1.1e+12]"),
    (("drives", "eta", 0), 1e-9, "drives.eta[0]", "a value in [0.1, 1e+05]"),
    (("drives", "J_m", 0), 1e3, "drives.J_m[0]", "a value in [1e-09, 10] kg m^2"),
    (("drives", "k_m", 2), 1e4, "drives.k_m[2]", "a value in [0.0001, 1e+03] N m/A"),
    (("drives", "i_peak", 0), 1e7, "drives.i_peak[0]", "a value in [0.001, 1e+04] A"),
    (("drives", "gear_stiffness", 0), 1e12, "drives.gear_stiffness[0]", "[1, 1e+10]"),
    (("friction", "joint", "smoothing_velocity"), 1e-300, "friction.joint.smoothing_velocity",
     "[1e-07, 100]"),
    (("joints", 0, "qd_max"), 1e6, "joints[0].qd_max", "a value in [0, 5.73e+04]"),  # deg/s
    (("tool", "xyz"), [0.0, 0.0, 1e8], "tool.xyz[2]", "|x| <= 2e+04"),
])
def test_implausible_values_are_refused(tmp_path, path, value, key, what):
    p = _write(tmp_path, _with(path, value))
    with pytest.raises(ConfigError) as info:
        load_robot(p)
    msg = str(info.value)
    assert msg.startswith(f"{p}: {key} = ") and what in msg, msg
    assert "(" in msg and ")" in msg   # the reason of the bound is given


@pytest.mark.parametrize("path, value, key", [
    (("links", 1, "mass"), 5000.0, "links[1].mass"),
    (("payload", "mass"), 3000.0, "payload.mass"),
    (("drives", "eta", 0), 2000.0, "drives.eta[0]"),
    (("drives", "J_m", 0), 1.0, "drives.J_m[0]"),
    (("drives", "encoder_counts", 0), 64, "drives.encoder_counts[0]"),
    (("drives", "current_bandwidth", 0), 100.0, "drives.current_bandwidth[0]"),
])
def test_unusual_values_warn_and_can_be_accepted(tmp_path, path, value, key):
    d = _with(path, value)
    p = _write(tmp_path, d)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_robot(p)
    msgs = [str(w.message) for w in caught if w.category is PlausibilityWarning]
    assert any(m.startswith(f"{p}: {key} = ") and "unusual for a real arm" in m
               and "accept_unusual = true" in m for m in msgs), msgs
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlausibilityWarning)
        load_robot(p, accept_unusual=True)
        load_robot(_write(tmp_path, {"accept_unusual": True, **d}, "r2.toml"))


def test_accept_unusual_does_not_accept_the_impossible(tmp_path):
    p = _write(tmp_path, {"accept_unusual": True, **_with(("links", 1, "mass"), 1e30)})
    with pytest.raises(ConfigError, match="links.1..mass"):
        load_robot(p, accept_unusual=True)


def test_inertia_beyond_mass_times_size_squared(tmp_path):
    # link 2 (10.7 kg) with moments x 1e4: 2390 kg m^2 needs a radius of 15 m, the arm is ~1 m
    p = _write(tmp_path, _with(("links", 1, "inertia"), [580.0, 2330.0, 2390.0, 0.0, 0.0, 0.0]))
    with pytest.raises(ConfigError, match=r"links\[1\].inertia = .*at most mass x size\^2"):
        load_robot(p)
    assert inertia_size_bound(10.7, 2.0) == pytest.approx(42.8)
    # every element of a body at most s from its COM: a thin ring of radius s has I = m s^2,
    # the largest moment a body that fits in the ball can have (the bound is tight)
    m, s = 3.0, 0.5
    assert m * s**2 == inertia_size_bound(m, s)


def test_gear_speed_up_of_motor_warns(tmp_path):
    # eta 1000 at 300 deg/s: the motor would turn at 5236 rad/s (50000 rpm)
    p = _write(tmp_path, _with(("drives", "eta", 0), 1000.0))
    with pytest.warns(PlausibilityWarning, match=r"drives.eta \* qd_max\[0\]"):
        load_robot(p)


def test_friction_the_drive_cannot_break_warns(tmp_path):
    p = _write(tmp_path, _with(("friction", "joint", "static"), [600.0, 10.7, 8.2, 3.2, 3.9, 0.37]))
    with pytest.warns(PlausibilityWarning, match="cannot start to move"):
        load_robot(p)


def test_bounds_have_reasons_and_order():
    for name, b in BOUNDS.items():
        assert b.reason, name
        seq = [x for x in (b.hard_lo, b.soft_lo, b.soft_hi, b.hard_hi) if x is not None]
        assert seq == sorted(seq), name


def test_urdf_with_zero_joints_is_refused(tmp_path):
    urdf = tmp_path / "weld.urdf"
    urdf.write_text('<robot name="w"><link name="a"/><link name="b"/><joint name="j" type="fixed">'
                    '<parent link="a"/><child link="b"/></joint></robot>')
    (tmp_path / "weld.drives.toml").write_text("[drives]\nk_m = []\n")
    with pytest.raises(ConfigError, match=r"weld.urdf: joint = 'no movable joints': a URDF with at "
                                          r"least one revolute joint"):
        load_robot(urdf)


# ---------------------------------------------------------------------------- the file itself
@pytest.mark.parametrize("data, what", [
    (("# Maß\n" + JR605_TOML.read_text()).encode("latin-1"), "another encoding"),
    (JR605_TOML.read_text().encode("utf-16"), "UTF-16"),
    (bytes(range(256)) * 4, "binary data"),
])
def test_files_that_are_not_utf8(tmp_path, data, what):
    p = tmp_path / "r.toml"
    p.write_bytes(data)
    with pytest.raises(ConfigError, match="UTF-8") as info:
        load_robot(p)
    assert what in str(info.value) and str(p) in str(info.value)


def test_deep_nesting_is_refused_before_parsing(tmp_path):
    p = tmp_path / "deep.toml"
    p.write_text("x = " + "[" * 100000 + "]" * 100000)
    with pytest.raises(ConfigError, match=f"nested more than {MAX_NESTING} deep"):
        read_toml(p)
    ok = tmp_path / "ok.toml"
    ok.write_text('a = [[1, 2], [3, "]]]"]]  # ]]]]\nb = """[[[["""\n')
    assert read_toml(ok) == {"a": [[1, 2], [3, "]]]"]], "b": "[[[["}


def test_unreadable_file(tmp_path, monkeypatch):
    p = tmp_path / "r.toml"
    p.write_bytes(JR605_TOML.read_bytes())
    import builtins

    real_open = builtins.open

    def deny(file, *a, **k):
        if str(file) == str(p):
            raise PermissionError(13, "Permission denied", str(file))
        return real_open(file, *a, **k)

    # root reads everything, so the refusal of the operating system is simulated
    monkeypatch.setattr(builtins, "open", deny)
    with pytest.raises(ConfigError, match=r"permission denied"):
        load_robot(p)


def test_fifo_is_refused_without_hanging(tmp_path):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    code = (f"import adrcarm\ntry:\n    adrcarm.load_robot({str(fifo)!r})\n"
            "except adrcarm.ConfigError as e:\n    print(e)\n")
    cp = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert "a named pipe (FIFO)" in cp.stdout, cp.stdout + cp.stderr
    from adrcarm.control import load_controller_config

    with pytest.raises(ConfigError, match="named pipe"):
        load_controller_config(fifo, "adrc")


@pytest.mark.parametrize("special", ["dir", "devnull", "loop", "long"])
def test_other_non_files(tmp_path, special):
    p = {"dir": tmp_path, "devnull": "/dev/null", "loop": tmp_path / "l.toml",
         "long": tmp_path / ("x" * 300 + ".toml")}[special]
    if special == "loop":
        os.symlink(p, p)
    with pytest.raises(ConfigError):
        read_toml(p)


def test_oversized_file(tmp_path):
    p = tmp_path / "big.toml"
    p.write_bytes(b"#" * (5 * 1024 * 1024))
    with pytest.raises(ConfigError, match="at most 4 MiB"):
        read_toml(p)


def test_bom_is_accepted(tmp_path):
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + b"a = 1\n")
    assert read_toml(p) == {"a": 1}
    np.testing.assert_equal(read_toml(p)["a"], 1)


def test_keys_nested_without_brackets(tmp_path):
    # dotted keys and headers nest tables without a bracket per level
    for text in (".".join(["a"] * 5000) + " = 1\n", "[" + ".".join(["a"] * 5000) + "]\nx = 1\n"):
        p = tmp_path / "deep.toml"
        p.write_text(text)
        with pytest.raises(ConfigError, match="nested more than 32 deep"):
            load_robot(p)


def test_config_error_shows_a_deeply_nested_value():
    d = x = {}
    for _ in range(5000):
        x["a"] = {}
        x = x["a"]
    assert str(ConfigError("f", "k", d, "e")).startswith("f: k = {'a': {'a': {")


@pytest.mark.parametrize("old, new, key", [
    ('<mass value="3.7"/>', '<mass value="nan"/>', "<link name='shoulder_link'>/mass@value = 'nan'"),
    ('xyz="0.0 0.0 0.089159"', 'xyz="0.0 0.089159"', "<joint name='shoulder_pan_joint'>/origin@xyz"),
])
def test_urdf_numbers_urdfdom_would_drop(tmp_path, old, new, key):
    # urdfdom prints an error for such an attribute and builds the link without its inertia
    src = ur5_urdf()
    if src is None:
        pytest.skip("example-robot-data not installed")
    text = src.read_text()
    assert old in text
    p = tmp_path / "ur5.urdf"
    p.write_text(text.replace(old, new, 1))
    with pytest.raises(ConfigError, match=f"{p}: {key}".replace("[", r"\[").replace("(", r"\(")):
        load_robot(p, drives=DATA / "ur5.drives.toml")
