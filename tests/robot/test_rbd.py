"""The compiled RNEA / CRBA / ABA of adrcarm.robot.rbd against Pinocchio's, on four robots."""

import glob
import site

import numpy as np
import pinocchio as pin
import pytest

import adrcarm
from adrcarm.robot import rbd
from _rbt_util import DATA

N_STATES = 100
TOL = 1e-10


def _erd(rel):
    for sp in site.getsitepackages():
        hits = glob.glob(f"{sp}/cmeel.prefix/share/example-robot-data/robots/{rel}")
        if hits:
            return hits[0]
    pytest.skip(f"example-robot-data ({rel}) not installed")


def _model(name):
    if name == "jr605":
        return adrcarm.load_robot("jr605").model
    if name == "puma560":
        return adrcarm.load_robot(DATA / "puma560_dh.toml").model
    if name == "ur5":
        return pin.buildModelFromUrdf(_erd("ur_description/urdf/ur5_robot.urdf"))
    if name == "panda":  # with its two prismatic fingers: a tree (both fingers hang on link 7)
        return pin.buildModelFromUrdf(_erd("panda_description/urdf/panda.urdf"))
    # a random tree of revolute and prismatic joints about unaligned axes
    rng = np.random.default_rng(7)
    m = pin.Model()
    parents = [0, 1, 2, 2, 4, 1]
    for k, p in enumerate(parents):
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        jm = pin.JointModelPrismaticUnaligned(axis) if k in (2, 5) else pin.JointModelRevoluteUnaligned(axis)
        jid = m.addJoint(p, jm, pin.SE3.Random(), f"j{k}")
        m.appendBodyToJoint(jid, pin.Inertia.Random(), pin.SE3.Identity())
    return m


@pytest.fixture(scope="module", params=["jr605", "puma560", "ur5", "panda", "unaligned_tree"])
def robot(request):
    m = _model(request.param)
    assert np.all(m.armature == 0)
    ch = rbd.chain_from_model(m)
    return request.param, m, ch, rbd.make_work(ch)


def _states(m, seed):
    rng = np.random.default_rng(seed)
    lo = np.maximum(m.lowerPositionLimit, -np.pi)
    hi = np.minimum(m.upperPositionLimit, np.pi)
    for _ in range(N_STATES):
        yield (rng.uniform(lo, hi), rng.uniform(-3, 3, m.nv), rng.uniform(-10, 10, m.nv),
               rng.uniform(0.0, 0.5, m.nv))


def _rel(x, ref):
    return np.abs(x - ref).max() / np.abs(ref).max()


def test_rnea_matches_pinocchio(robot):
    name, m, ch, wk = robot
    d = m.createData()
    tau = np.empty(m.nv)
    worst = 0.0
    for q, v, a, _ in _states(m, 1):
        rbd.rnea(ch, wk, q, v, a, tau)
        worst = max(worst, _rel(tau, pin.rnea(m, d, q, v, a)))
        rbd.nonlinear_effects(ch, wk, q, v, tau)
        worst = max(worst, _rel(tau, pin.nonLinearEffects(m, d, q, v)))
    assert worst < TOL, (name, worst)


def test_crba_matches_pinocchio_with_armature(robot):
    name, m, ch, wk = robot
    M = np.full((m.nv, m.nv), np.nan)  # every entry must be written, zeros of other branches too
    worst = 0.0
    for q, _, _, arm in _states(m, 2):
        mr = pin.Model(m)
        mr.armature = arm
        ref = pin.crba(mr, mr.createData(), q)
        ref = np.triu(ref) + np.triu(ref, 1).T
        rbd.crba(ch, wk, q, arm, M)
        worst = max(worst, _rel(M, ref))
    assert worst < TOL, (name, worst)
    np.testing.assert_array_equal(M, M.T)


def test_aba_matches_pinocchio_with_armature(robot):
    name, m, ch, wk = robot
    qdd = np.empty(m.nv)
    worst = 0.0
    for q, v, tau, arm in _states(m, 3):
        mr = pin.Model(m)
        mr.armature = arm
        rbd.aba(ch, wk, q, v, tau, arm, qdd)
        worst = max(worst, _rel(qdd, pin.aba(mr, mr.createData(), q, v, tau)))
    assert worst < TOL, (name, worst)


def test_aba_inverts_rnea(robot):
    # a round trip independent of Pinocchio: M qdd + nle = tau  <=>  qdd = ABA(tau)
    name, m, ch, wk = robot
    tau, qdd = np.empty(m.nv), np.empty(m.nv)
    for q, v, a, _ in _states(m, 4):
        rbd.rnea(ch, wk, q, v, a, tau)
        rbd.aba(ch, wk, q, v, tau, wk.zero, qdd)
        np.testing.assert_allclose(qdd, a, rtol=0, atol=1e-8 * np.abs(a).max())


def test_puma560_file_gives_corkes_gravity_load():
    # Robotics Toolbox (Corke): p560.gravload(qz) = [0 37.4837 0.2489 0 0 0] N m (zero pose)
    m = _model("puma560")
    ch = rbd.chain_from_model(m)
    g = np.empty(6)
    rbd.nonlinear_effects(ch, rbd.make_work(ch), np.zeros(6), np.zeros(6), g)
    np.testing.assert_allclose(g, [0, 37.4837, 0.2489, 0, 0, 0], atol=5e-5)


def test_unsupported_joints_are_refused_by_name():
    m = pin.buildSampleModelHumanoidRandom()  # a free-flyer root
    with pytest.raises(ValueError, match="only 1-DoF joints"):
        rbd.chain_from_model(m)
    m = pin.Model()
    m.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(ValueError, match="only 1-DoF joints"):
        rbd.chain_from_model(m)


def test_axis_aligned_fast_path_equals_the_general_products(robot):
    # joints about +x/+y/+z read S's one non-zero coordinate instead of multiplying by S; with
    # unit_axis = -1 every product with S is formed in full. The skipped terms are exact zeros, so
    # both must agree to the last bit (a wrong coordinate index would not).
    name, m, ch, wk = robot
    general = ch._replace(unit_axis=np.full_like(ch.unit_axis, -1))
    if np.all(ch.unit_axis < 0):
        pytest.skip(f"{name}: no axis-aligned joint")
    wg = rbd.make_work(general)
    a1, a2 = np.empty(m.nv), np.empty(m.nv)
    M1, M2 = np.empty((m.nv, m.nv)), np.empty((m.nv, m.nv))
    for q, v, a, arm in _states(m, 5):
        rbd.aba(ch, wk, q, v, a, arm, a1)
        rbd.aba(general, wg, q, v, a, arm, a2)
        np.testing.assert_array_equal(a1, a2)
        rbd.rnea(ch, wk, q, v, a, a1)
        rbd.rnea(general, wg, q, v, a, a2)
        np.testing.assert_array_equal(a1, a2)
        rbd.crba(ch, wk, q, arm, M1)
        rbd.crba(general, wg, q, arm, M2)
        np.testing.assert_array_equal(M1, M2)


def test_unit_axis_marks_exactly_the_unit_motion_subspaces(robot):
    name, m, ch, _ = robot
    for k in range(m.nv):
        e = np.zeros(6)
        if ch.unit_axis[k] >= 0:
            e[ch.unit_axis[k]] = 1.0
            np.testing.assert_array_equal(ch.S[k], e)
        else:
            assert np.count_nonzero(ch.S[k]) != 1 or ch.S[k].max() != 1.0


def test_frame_positions_match_pinocchio_fk(robot):
    # every frame of the model (joint frames, fixed links, the tool) at 100 random states
    name, m, ch, wk = robot
    d = m.createData()
    Q = np.array([q for q, _, _, _ in _states(m, 6)])
    worst = 0.0
    for fid, f in enumerate(m.frames):
        if f.parentJoint == 0:
            continue
        out = np.empty((len(Q), 3))
        rbd.frame_positions(ch, wk, Q, f.parentJoint - 1, np.array(f.placement.translation), out)
        for q, x in zip(Q, out):
            pin.forwardKinematics(m, d, q)
            ref = pin.updateFramePlacement(m, d, fid).translation
            worst = max(worst, np.abs(x - ref).max())
    assert worst < 1e-12, (name, worst)


def test_robot_frame_positions_are_the_fk_translations():
    # the JR605 as loaded: payload, tool frame and base placement included
    r = adrcarm.load_robot("jr605")
    Q = np.random.default_rng(8).uniform(r.q_min, r.q_max, (50, r.n))
    ref = np.array([r.fk(q)[:3, 3] for q in Q])
    np.testing.assert_allclose(r.frame_positions(Q), ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(r.frame_positions(Q, "flange"),
                               [r.fk(q, "flange")[:3, 3] for q in Q], rtol=0, atol=1e-13)
    with pytest.raises(adrcarm.errors.ConfigError, match="frame_positions"):
        r.frame_positions(Q[:, :5])
