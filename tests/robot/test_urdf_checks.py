"""A URDF and its drive file are refused, as a robot TOML is, when the model cannot represent
them as written or their numbers are implausible: each refusal with a small URDF written here
(the control case loads), and the shipped URDF robots still load without a warning."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import adrcarm
from adrcarm.errors import ConfigError

DRIVES = """name = "one"
[drives]
k_m = [0.3]
eta = [50.0]
J_m = [1e-4]
i_peak = [10.0]
current_bandwidth = [6000.0]
encoder_counts = [131072]
"""
#: the drive file of the two-joint URDF
DRIVES2 = """name = "one"
[drives]
k_m = [0.3, 0.3]
eta = [50.0, 50.0]
J_m = [1e-4, 1e-4]
i_peak = [10.0, 10.0]
current_bandwidth = [6000.0, 6000.0]
encoder_counts = [131072, 131072]
"""
LIMIT = 'lower="-3" upper="3" velocity="3" effort="100"'
SECOND = """<link name="arm2"><inertial><mass value="1"/>
<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j2" type="revolute"><parent link="PARENT"/><child link="arm2"/><origin xyz="0.3 0 0"/>
<axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="3" effort="100"/>EXTRA</joint>"""


def urdf(kind="revolute", axis="0 0 1", origin="0 0 0", limit=LIMIT, more=""):
    return f"""<?xml version="1.0"?>
<robot name="one"><link name="base"/>
<link name="arm"><inertial><origin xyz="0.1 0 0"/><mass value="2"/>
<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j1" type="{kind}"><parent link="base"/><child link="arm"/><origin xyz="{origin}"/>
<axis xyz="{axis}"/><limit {limit}/></joint>{more}</robot>"""


def second(parent="arm", extra=""):
    return SECOND.replace("PARENT", parent).replace("EXTRA", extra)


def load(tmp_path, text, drives=DRIVES):
    f = tmp_path / "one.urdf"
    f.write_text(text)
    (tmp_path / "one.drives.toml").write_text(drives)
    return adrcarm.load_robot(f)


def test_the_control_urdfs_load(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = load(tmp_path, urdf())
        assert r.n == 1 and r.name == "one"
        assert load(tmp_path, urdf(more=second()), DRIVES2).n == 2


def add_tool_frame(drives, frame):
    return drives.replace('name = "one"', f'name = "one"\ntool_frame = "{frame}"')


URDF_REFUSALS = {
    "continuous joint": (urdf("continuous"), DRIVES, r"one\.urdf: <joint name='j1'>@type = 'continuous'"),
    "prismatic joint": (urdf("prismatic"), DRIVES, r"<joint name='j1'>@type = 'prismatic'.*revolute"),
    "floating joint": (urdf("floating"), DRIVES, r"<joint name='j1'>@type = 'floating'"),
    "planar joint": (urdf("planar"), DRIVES, r"<joint name='j1'>@type = 'planar'"),
    "mimic joint": (urdf(more=second(extra='<mimic joint="j1" multiplier="1"/>')), DRIVES2,
                    r"<joint name='j2'>/mimic = 'j1': .*locked_joints"),
    "zero axis": (urdf(axis="0 0 0"), DRIVES, r"<joint name='j1'>/axis@xyz = '0 0 0': a direction"),
    "axis too short to normalise": (urdf(axis="1e-300 0 0"), DRIVES, r"/axis@xyz = '1e-300 0 0'"),
    "huge base placement": (urdf(origin="1e6 0 0"), DRIVES, r"<joint name='j1'>/origin@xyz\[0\] = 1000000\.0"),
    "huge link length": (urdf(more=second().replace('xyz="0.3 0 0"', 'xyz="0 300 0"')), DRIVES2,
                         r"<joint name='j2'>/origin@xyz\[1\] = 300\.0: a value with \|x\| <= 20 m"),
    "lower = upper": (urdf(limit='lower="1" upper="1" velocity="3" effort="100"'), DRIVES,
                      r"one\.urdf: <joint name='j1'>/limit@lower = 1\.0: a lower limit below the upper"),
    "lower > upper": (urdf(limit='lower="2" upper="1" velocity="3" effort="100"'), DRIVES,
                      r"<joint name='j1'>/limit@lower = 2\.0"),
    "no position limits": (urdf(limit='velocity="3" effort="100"'), DRIVES, r"/limit@lower = 0\.0"),
    "limits of a thousand turns": (urdf(limit='lower="-1e4" upper="1e4" velocity="3" effort="100"'), DRIVES,
                                   r"/limit@lower = -10000\.0: a value with \|x\| <= 628 rad"),
    "speed zero": (urdf(limit='lower="-3" upper="3" velocity="0" effort="100"'), DRIVES,
                   r"<joint name='j1'>/limit@velocity = 0\.0: a joint speed > 0"),
    "absurd speed": (urdf(limit='lower="-3" upper="3" velocity="1e9" effort="100"'), DRIVES,
                     r"one\.urdf: <joint name='j1'>/limit@velocity = 1000000000\.0"),
    "absurd effort": (urdf(limit='lower="-3" upper="3" velocity="3" effort="1e30"'), DRIVES,
                      r"<joint name='j1'>/limit@effort = 1e\+30: a value in \[0, 1e\+07\] N m"),
}
DRIVE_REFUSALS = {
    "tool frame on the base": (urdf(), add_tool_frame(DRIVES, "base"),
                               r"one\.drives\.toml: tool_frame = 'base': .*on the base.*j1"),
    "tool frame on a side branch": (urdf(more=second() + '<link name="side"/><joint name="js" type="fixed">'
                                         '<parent link="base"/><child link="side"/></joint>'),
                                    add_tool_frame(DRIVES2, "side"), r"tool_frame = 'side'.*j1, j2 do not move"),
    "tool frame on one of two chains": (urdf(more=second(parent="base")), add_tool_frame(DRIVES2, "arm2"),
                                        r"tool_frame = 'arm2'.*moved by joint j2.*j1 do not move"),
    "unknown tool frame": (urdf(), add_tool_frame(DRIVES, "arn"), r"tool_frame = 'arn'.*did you mean 'arm'"),
    "unknown locked joint": (urdf(more=second()), DRIVES.replace('name = "one"', 'locked_joints = ["jj2"]'),
                             r"locked_joints = 'jj2': not a joint of the URDF; did you mean 'j2'"),
    "a locked joint twice": (urdf(more=second()), DRIVES.replace('name = "one"', 'locked_joints = ["j2", "j2"]'),
                             r"one\.drives\.toml: locked_joints = 'j2': each joint named once"),
    "too many drives": (urdf(), DRIVES2, r"drives\.k_m = \[0\.3, 0\.3\]: expected an array of 1 numbers"),
    "name not a string": (urdf(), DRIVES.replace('name = "one"', "name = 5"), r"name = 5: a non-empty string"),
    "name empty": (urdf(), DRIVES.replace('name = "one"', 'name = ""'), r"name = '': a non-empty string"),
}


@pytest.mark.parametrize("case", sorted(URDF_REFUSALS) + sorted(DRIVE_REFUSALS))
def test_refused(tmp_path, case):
    text, drives, match = {**URDF_REFUSALS, **DRIVE_REFUSALS}[case]
    with pytest.raises(ConfigError, match=match) as info:
        load(tmp_path, text, drives)
    assert len(str(info.value).splitlines()) == 1


def test_a_locked_joint_may_be_of_any_type(tmp_path):
    """The panda's fingers are prismatic and mimic each other: locked, the arm loads."""
    more = second(extra='<mimic joint="j1"/>').replace('type="revolute"', 'type="prismatic"')
    r = load(tmp_path, urdf(more=more), DRIVES.replace('name = "one"', 'locked_joints = ["j2"]'))
    assert r.n == 1


def test_a_non_unit_axis_is_normalised_as_the_urdf_format_says(tmp_path):
    q = np.array([0.4])
    a = load(tmp_path, urdf(axis="0 0 2"))
    b = load(tmp_path, urdf(axis="0 0 1"))
    np.testing.assert_allclose(a.jacobian(q), b.jacobian(q), atol=1e-15)


@pytest.mark.parametrize("name", ["ur5", "panda", "jr605"])
def test_the_shipped_robots_load_without_a_warning(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = adrcarm.load_robot(name)
    assert r.n == {"ur5": 6, "panda": 7, "jr605": 6}[name]
