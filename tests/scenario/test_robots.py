"""The built-in URDF robots (UR5, Panda of example-robot-data) load right and track their circle."""

import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import adrcarm
from adrcarm.robot.loader import example_robot_data_file
from adrcarm.scenario import execute_run, load_scenario_dict, resolve, set_dotted

URDF = {"ur5": "ur_description/urdf/ur5_robot.urdf", "panda": "panda_description/urdf/panda.urdf"}


@pytest.mark.parametrize("name, n", [("ur5", 6), ("panda", 7)])
def test_mass_matrix_is_the_urdf_arm_plus_payload_and_armature(name, n):
    """Against a model built here from the URDF alone (fingers locked, payload added by hand)."""
    robot = adrcarm.load_robot(name)
    assert robot.n == n
    model = pin.buildModelFromUrdf(str(example_robot_data_file(URDF[name])))
    if name == "panda":
        locked = [model.getJointId(j) for j in ("panda_finger_joint1", "panda_finger_joint2")]
        model = pin.buildReducedModel(model, locked, pin.neutral(model))
    frame = model.frames[model.getFrameId({"ur5": "tool0", "panda": "panda_hand_tcp"}[name])]
    pay = pin.Inertia(robot.payload.mass, np.asarray(robot.payload.com), np.zeros((3, 3)))
    model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + frame.placement.act(pay)
    q = robot.q_home + 0.1
    M = pin.crba(model, model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T + np.diag(robot.drives.armature)
    np.testing.assert_allclose(robot.mass_matrix(q), M, rtol=1e-12, atol=1e-12)


def test_the_first_urdf_robot_of_a_process_has_finite_dynamics():
    """The loader once kept a view into model.frames across addFrame: the first URDF robot of a
    process could read freed memory (a NaN payload inertia)."""
    code = ("import numpy as np, adrcarm\n"
            "for name in ('ur5', 'panda', 'ur5'):\n"
            "    r = adrcarm.load_robot(name)\n"
            "    assert np.isfinite(r.mass_matrix(r.q_home)).all(), name\n"
            "    assert np.isfinite(r.model.inertias[r.model.njoints - 1].inertia).all(), name\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


@pytest.mark.parametrize("name", ["ur5-circle", "panda-circle"])
def test_each_arm_tracks_its_circle_closed_loop(name):
    """The first second of the shipped circle, cascade ADRC on the paper plant: the encoders
    through FK stay within 0.05 mm of the reference (the JR605 manages 0.017 mm)."""
    d, src = load_scenario_dict(name)
    d = set_dotted(d, "duration", 1.0)
    spec = next(r for r in resolve(d, src).runs() if r.controller.kind == "adrc")
    out = execute_run(spec)
    assert out.status == "ok", out.diagnosis
    m = out.metrics
    assert 0 < m.cartesian_max_error_mm < 0.05
    assert m.contour_max_error_mm <= m.cartesian_max_error_mm + 1e-9
    assert len(m.joint_max_error_rad) == spec.load_robot().n


def test_panda_joint_friction_has_the_levels_identified_by_gaz_2019():
    """Gaz et al. (RA-L 2019) identify tau_f = phi1 / (1 + exp(-phi2 (dq + phi3))) - const per joint;
    its levels at large |dq| span phi1, so the drive file's symmetric law must reach +-phi1 / 2,
    and, having no viscous term, stay there."""
    phi1 = np.array([0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489])
    phi2 = np.array([5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336])
    phi3 = np.array([0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526])

    def gaz(v):
        return phi1 / (1 + np.exp(-phi2 * (v + phi3))) - phi1 / (1 + np.exp(-phi2 * phi3))

    f = adrcarm.load_robot("panda").friction_joint
    for v in (2.0, 5.0):
        span = f.torque(np.full(7, v)) - f.torque(np.full(7, -v))
        np.testing.assert_allclose(span, gaz(np.full(7, v)) - gaz(np.full(7, -v)), rtol=5e-4)
    np.testing.assert_allclose(f.torque(np.zeros(7)), gaz(np.zeros(7)), atol=1e-15)   # both 0 at rest


def test_the_sequence_example_means_what_its_comment_says():
    """jr605-sequence: the robot read from its file, the plant's payload unknown to the model,
    two load torques; its reference starts at `start`, stops at the line's end and ends at the
    arc's end (FK of the IK'd joint reference, a round trip), and the first 0.6 s run."""
    from adrcarm.scenario.run import build_run

    d, src = load_scenario_dict("jr605-sequence")
    s = resolve(d, src)
    assert [c.kind for c in s.controllers] == ["adrc", "pi+ff"]
    spec = s.runs()[0]
    robot = spec.load_robot()
    assert str(robot.source).endswith("data/jr605.toml")
    assert spec.plant.payload_mass == 5.0 and spec.nominal.payload_mass == 3.6
    plant, ctrl, ref, _ = build_run(spec)
    tool = lambda q: robot.fk(q)[:3, 3]
    seg = d["path"]["segments"]
    np.testing.assert_allclose(tool(ref.q[0]), d["path"]["start"], atol=1e-7)
    np.testing.assert_allclose(tool(ref.q[-1]), seg[1]["end"], atol=1e-7)
    at_rest = np.flatnonzero(np.all(np.abs(ref.qd) < 1e-12, axis=1))
    assert min(np.linalg.norm(tool(ref.q[k]) - seg[0]["end"]) for k in at_rest[::25]) < 1e-7   # the dwell
    out = execute_run(set_dotted_spec(d, src, 0.6))
    assert out.status == "ok", out.diagnosis
    assert 0 < out.metrics.cartesian_max_error_mm < 0.2


def test_the_joint_example_visits_its_waypoints():
    """ur5-joint: the reference passes through every waypoint at the end of each move, moves
    at most the robot's speed limits, and the first 0.6 s run."""
    from adrcarm.scenario.run import build_run

    d, src = load_scenario_dict("ur5-joint")
    spec = resolve(d, src).runs()[0]
    _, _, ref, _ = build_run(spec)
    wp, dur = np.array(d["path"]["waypoints"]), d["path"]["durations"]
    t_stop = d["path"]["hold_before"] + np.cumsum([0.0, *dur])
    for t, q in zip(t_stop, wp):
        np.testing.assert_allclose(ref.q[int(round(t / ref.dt))], q, atol=1e-9)
    assert (np.abs(ref.qd) <= spec.load_robot().qd_max + 1e-9).all()
    out = execute_run(set_dotted_spec(d, src, 0.6))
    assert out.status == "ok", out.diagnosis


def set_dotted_spec(d, src, duration):
    """The scenario's first run, cut to ``duration`` s."""
    return resolve(set_dotted(d, "duration", duration), src).runs()[0]
