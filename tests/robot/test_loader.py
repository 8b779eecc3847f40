"""Robot files: loading and one clear ConfigError per mistake (file, key, value, fix)."""

from __future__ import annotations

import re

import numpy as np
import pytest

import adrcarm
from adrcarm.errors import ConfigError
from _rbt_util import DATA, JR605_TOML, ur5_urdf

TEXT = JR605_TOML.read_text()


def _sub(old: str, new: str, count: int = 1) -> str:
    assert old in TEXT, old
    return TEXT.replace(old, new, count)


BAD = {
    # case: (modified text, substrings the message must contain)
    "missing key": (re.sub(r'^name = .*\n', "", TEXT, count=1, flags=re.M), ["name", "missing"]),
    "unknown key": (_sub("mass = 10.7", "mas = 10.7"), ["links[1].mas", "did you mean 'mass'"]),
    "unknown top key": (_sub("[payload]", "[paylaod]"), ["paylaod", "did you mean 'payload'"]),
    "array length": (_sub("k_m = [0.354, 0.354, 0.283, 0.276, 0.276, 0.226]",
                          "k_m = [0.354, 0.354, 0.283, 0.276, 0.276]"),
                     ["drives.k_m", "6 numbers", "got 5"]),
    "negative mass": (_sub("mass = 10.7", "mass = -10.7"), ["links[1].mass", ">= 0"]),
    "not positive definite": (_sub("inertia = [0.058, 0.233, 0.239", "inertia = [-0.058, 0.233, "
                                   "0.239"), ["links[1].inertia", "positive semi-definite"]),
    "triangle inequality": (_sub("inertia = [0.058, 0.233, 0.239", "inertia = [0.058, 0.0233, "
                                 "0.239"), ["links[1].inertia", "triangle inequality"]),
    "negative extra inertia": (_sub("J_extra = [0.0,", "J_extra = [-1e-5,"), ["drives.J_extra[0]", ">= 0"]),
    "zero gear ratio": (_sub("eta = [81.0,", "eta = [0.0,"), ["drives.eta[0]", "gear ratio"]),
    "negative gear ratio": (_sub("eta = [81.0,", "eta = [-81.0,"), ["drives.eta[0]", "> 0"]),
    "k_m not positive": (_sub("k_m = [0.354,", "k_m = [0.0,"), ["drives.k_m[0]", "> 0"]),
    "q_min >= q_max": (_sub("q_min = -170.0", "q_min = 170.0"), ["joints[0].q_min", "q_max"]),
    "bad convention": (_sub('convention = "mdh"', 'convention = "craig"'), ["convention", "mdh"]),
    "wrong type": (_sub("a = 360.0", 'a = "360"'), ["joints[2].a", "number"]),
    "q_home outside limits": (_sub("q_home = [0.0, -90.0", "q_home = [0.0, 90.0"),
                              ["q_home[1]", "joint limits"]),
    "missing drives key": (_sub("k_m = [0.354, 0.354, 0.283, 0.276, 0.276, 0.226]", ""),
                           ["drives.k_m", "missing"]),
    "bad unit": (_sub('length = "mm"', 'length = "cm"'), ["units.length", "mm"]),
    "syntax error": (_sub("eta = [81.0,", "eta = [81.0,,"), ["<syntax>", "line"]),
    "fractional encoder counts": (_sub("encoder_counts = [131072,", "encoder_counts = [0.5,"),
                                  ["drives.encoder_counts[0]", "0.5", "whole number"]),
    "numbers read as numbers": (_sub("eta = [81.0,", "eta = [-81.0,"), ["= -81.0:"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_file_gives_one_clear_message(case, tmp_path):
    text, needles = BAD[case]
    f = tmp_path / "broken_robot.toml"
    f.write_text(text)
    with pytest.raises(ConfigError) as exc:
        adrcarm.load_robot(f)
    msg = str(exc.value)
    assert "broken_robot.toml" in msg, msg
    for s in needles:
        assert s in msg, (s, msg)
    assert exc.value.key and exc.value.file.endswith("broken_robot.toml")


def test_file_not_found(tmp_path):
    with pytest.raises(ConfigError, match="nothere.toml.*file not found"):
        adrcarm.load_robot(tmp_path / "nothere.toml")


def test_unknown_builtin_name_suggests():
    with pytest.raises(ConfigError, match="did you mean 'jr605'"):
        adrcarm.load_robot("jr650")


def test_builtin_and_file_paths_load_the_same():
    a = adrcarm.load_robot("jr605")
    b = adrcarm.load_robot(str(JR605_TOML))
    q = np.array([0.1, -1.2, 0.3, 0.4, 1.0, -0.2])
    np.testing.assert_allclose(a.fk(q), b.fk(q))
    assert a.n == 6 and a.name == "jr605"
    np.testing.assert_allclose(a.q_home, [0, -np.pi / 2, 0, 0, np.pi / 2, 0])
    np.testing.assert_allclose(a.drives.J_m[0], 0.130e-3)
    assert np.all(np.isfinite(a.drives.gear_stiffness))


def test_every_number_in_jr605_has_a_source():
    for line in TEXT.splitlines():
        s = line.strip()
        if not s or s.startswith("#") or s.startswith("[") or "=" not in s:
            continue
        value = s.split("#")[0].split("=", 1)[1].strip()
        if not value.startswith('"') and re.search(r"\d", value):
            assert "#" in s, f"no source comment: {line}"


def test_gear_stiffness_inf_means_rigid(tmp_path):
    f = tmp_path / "rigid.toml"
    f.write_text(_sub("gear_stiffness = [3.0e4, 3.0e4, 2.0e4, 5.0e3, 5.0e3, 2.0e3]",
                      'gear_stiffness = ["inf", inf, 3e4, 5e3, 5e3, 2e3]'))
    r = adrcarm.load_robot(f)
    assert list(r.drives.rigid) == [True, True, False, False, False, False]


def test_urdf_that_does_not_parse(tmp_path):
    f = tmp_path / "broken.urdf"
    f.write_text("<robot name='x'><link name='a'></robot")
    (tmp_path / "broken.drives.toml").write_text((DATA / "ur5.drives.toml").read_text())
    with pytest.raises(ConfigError, match="broken.urdf"):
        adrcarm.load_robot(f)


def test_urdf_needs_drive_file(tmp_path):
    p = ur5_urdf()
    if p is None:
        pytest.skip("example-robot-data not installed")
    f = tmp_path / "ur5.urdf"
    f.write_text(p.read_text())
    with pytest.raises(ConfigError, match="ur5.drives.toml"):
        adrcarm.load_robot(f)
    (tmp_path / "ur5.drives.toml").write_text((DATA / "ur5.drives.toml").read_text())
    r = adrcarm.load_robot(f)        # found beside the URDF
    assert r.n == 6 and r.name == "ur5"


def test_urdf_bad_tool_frame(tmp_path):
    p = ur5_urdf()
    if p is None:
        pytest.skip("example-robot-data not installed")
    d = tmp_path / "d.toml"
    d.write_text((DATA / "ur5.drives.toml").read_text().replace('"tool0"', '"tool1"'))
    with pytest.raises(ConfigError, match=r"d\.toml: tool_frame.*did you mean 'tool0'"):
        adrcarm.load_robot(p, drives=d)


def test_urdf_tool_transform(ur5):
    # the drive file puts the tool point 50 mm along tool0's z axis
    T0 = ur5.fk(ur5.q_home, "tool0")
    T = ur5.fk(ur5.q_home)
    np.testing.assert_allclose(T[:3, 3], T0[:3, 3] + 0.05 * T0[:3, 2], atol=1e-12)


def test_rated_current_and_extra_inertia_of_the_drives(tmp_path):
    """jr605.toml: i_rated is its i_peak comment's rated torque / k_m, J_extra zeros; a robot file
    without them: i_peak / 3 and zeros."""
    jr = adrcarm.load_robot("jr605")
    np.testing.assert_allclose(jr.drives.i_rated, np.array([2.4, 2.4, 1.27, 0.64, 0.64, 0.32]) / jr.drives.k_m,
                               rtol=5e-3)   # three digits
    np.testing.assert_array_equal(jr.drives.J_extra, 0.0)
    np.testing.assert_array_equal(jr.drives.armature, jr.drives.eta**2 * jr.drives.J_m)
    bare = adrcarm.load_robot(DATA / "puma560_dh.toml")
    f = tmp_path / "rated.toml"
    f.write_text(_sub("i_rated = [6.78,", "i_rated = [500.0,"))
    with pytest.warns(adrcarm.errors.PlausibilityWarning, match=r"drives.i_rated\[0\].*i_peak"):
        adrcarm.load_robot(f)
    np.testing.assert_allclose(bare.drives.i_rated, bare.drives.i_peak / 3)
    np.testing.assert_array_equal(bare.drives.J_extra, 0.0)
