"""Forward/inverse kinematics and Jacobians of the JR605 (and the UR5 URDF)."""

from __future__ import annotations

import numpy as np
import pytest

import adrcarm
from adrcarm.errors import KinematicsError

from _rbt_util import DATA, JR605_TOML, Q0


def test_fk_at_q0_is_point_A_with_z6_down(jr605):
    T = jr605.fk(Q0)
    np.testing.assert_allclose(T[:3, 3] * 1e3, [376.5, 0.0, 331.0], atol=1e-9)
    np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)
    # the flange (frame 6) is 119 mm above the tool point
    np.testing.assert_allclose(jr605.fk(Q0, "flange")[:3, 3] * 1e3, [376.5, 0, 450], atol=1e-9)


def _random_q(robot, rng, margin=0.05):
    lo = np.maximum(robot.q_min, -np.pi) + margin
    hi = np.minimum(robot.q_max, np.pi) - margin
    return rng.uniform(lo, hi)


def test_ik_round_trip_every_branch(jr605):
    rng = np.random.default_rng(2024)
    n_branches = []
    for _ in range(150):
        q = _random_q(jr605, rng)
        if abs(np.sin(q[4])) < 0.05:
            continue
        T = jr605.fk(q)
        sols = jr605.ik_all(T)
        n_branches.append(len(sols))
        # every branch reproduces the pose and respects the limits
        for s in sols:
            np.testing.assert_allclose(jr605.fk(s), T, atol=1e-9)
            assert np.all(s >= jr605.q_min - 1e-12) and np.all(s <= jr605.q_max + 1e-12)
        # the branch nearest the generating q is q itself
        np.testing.assert_allclose(jr605.ik(T, q), q, atol=1e-9)
        # the solutions are distinct
        for i in range(len(sols)):
            for j in range(i + 1, len(sols)):
                assert np.abs(np.angle(np.exp(1j * (sols[i] - sols[j])))).max() > 1e-6
    assert max(n_branches) == 8
    assert min(n_branches) >= 1


def test_ik_at_q0_finds_q0_and_its_wrist_flip(jr605):
    T = jr605.fk(Q0)
    sols = jr605.ik_all(T)
    # the other shoulder needs q1 = 180 deg (limit 170); the other elbow leaves the q3 range
    flip = Q0 + np.array([0, 0, 0, -np.pi, -np.pi, -np.pi])
    assert any(np.allclose(s, Q0, atol=1e-12) for s in sols)
    assert any(np.allclose(np.cos(s - flip), 1.0, atol=1e-12) for s in sols)
    np.testing.assert_allclose(jr605.ik(T, Q0 + 0.1), Q0, atol=1e-12)


def test_ik_continuous_along_a_path(jr605):
    T0 = jr605.fk(Q0)
    q = Q0.copy()
    for k in range(1, 60):
        T = T0.copy()
        T[:3, 3] += 0.02 * np.array([1 - np.cos(0.1 * k), np.sin(0.1 * k), 0.0])
        qn = jr605.ik(T, q)
        assert np.abs(qn - q).max() < 0.05
        q = qn


def test_unreachable_pose_names_the_pose_and_distance(jr605):
    T = jr605.fk(Q0)
    T[:3, 3] = [1.5, 0.0, 0.331]
    with pytest.raises(KinematicsError, match=r"1500\.0, 0\.0, 331\.0\) mm: out of reach by"):
        jr605.ik(T, Q0)


def test_wrist_singular_pose_raises(jr605):
    q = Q0.copy()
    q[4] = 0.0
    with pytest.raises(KinematicsError, match="wrist singular"):
        jr605.ik_all(jr605.fk(q))


def test_joint_limit_pose_raises(tmp_path):
    text = JR605_TOML.read_text().replace("q_min = -170.0", "q_min = -10.0", 1)
    text = text.replace("q_max = 170.0", "q_max = 10.0", 1)
    f = tmp_path / "narrow.toml"
    f.write_text(text)
    r = adrcarm.load_robot(f)
    q = np.array([np.pi / 2, -np.pi / 2, 0.0, 0.0, np.pi / 2, 0.0])   # q1 = 90 deg, limit 10
    T = adrcarm.load_robot("jr605").fk(q)
    with pytest.raises(KinematicsError, match="joint 1 limit"):
        r.ik(T, r.q_home)
    with pytest.raises(KinematicsError, match="joint 1 limit"):
        r.ik_all(T)


def test_jacobian_matches_finite_differences(jr605):
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = _random_q(jr605, rng)
        J = jr605.jacobian(q)
        h = 1e-7
        T = jr605.fk(q)
        Jn = np.zeros((6, 6))
        for k in range(6):
            dq = np.zeros(6)
            dq[k] = h
            Tp, Tm = jr605.fk(q + dq), jr605.fk(q - dq)
            Jn[:3, k] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T[:3, :3].T
            Jn[3:, k] = [dR[2, 1], dR[0, 2], dR[1, 0]]
        np.testing.assert_allclose(J, Jn, atol=1e-6)


def test_jacobian_dot_qd_matches_finite_differences(jr605):
    rng = np.random.default_rng(6)
    for _ in range(5):
        q = _random_q(jr605, rng)
        qd = rng.normal(size=6)
        h = 1e-6
        Jd = (jr605.jacobian(q + h * qd) - jr605.jacobian(q - h * qd)) / (2 * h)
        np.testing.assert_allclose(jr605.jacobian_dot_qd(q, qd), Jd @ qd, atol=1e-6)


def test_dh_and_mdh_descriptions_agree(jr605):
    dh = adrcarm.load_robot(DATA / "jr605_dh.toml")
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = rng.uniform(-3, 3, 6)
        qd, qdd = rng.normal(size=6), rng.normal(size=6)
        np.testing.assert_allclose(dh.fk(q), jr605.fk(q), atol=1e-12)
        np.testing.assert_allclose(dh.jacobian(q), jr605.jacobian(q), atol=1e-12)
        np.testing.assert_allclose(dh.inverse_dynamics(q, qd, qdd),
                                   jr605.inverse_dynamics(q, qd, qdd), atol=1e-10)
    # the standard-DH robot is not PUMA-type: numerical IK must still find q0
    np.testing.assert_allclose(dh.ik(dh.fk(Q0), Q0 + 0.05), Q0, atol=1e-8)


def test_ur5_numerical_ik(ur5):
    rng = np.random.default_rng(8)
    for _ in range(3):
        q = ur5.q_home + rng.uniform(-0.3, 0.3, 6)
        T = ur5.fk(q)
        qs = ur5.ik(T, q + 0.02)
        np.testing.assert_allclose(ur5.fk(qs), T, atol=1e-8)
