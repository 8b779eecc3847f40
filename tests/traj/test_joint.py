"""Joint references through IK: consistency, FK reproduction, orientation, refusals."""

import math

import numpy as np
import pytest

import adrcarm
from adrcarm.errors import ConfigError, TrajectoryError
from adrcarm.traj import (PAPER_A, Arc, JointReference, arc_trajectory, circle_trajectory,
                          joint_reference, joint_waypoints, line_trajectory, paper_circle,
                          path_trajectory)

POINT = r"t = \d+\.\d+ s, tool point \(-?\d+\.\d+, -?\d+\.\d+, -?\d+\.\d+\) mm"


@pytest.fixture(scope="module")
def robot():
    return adrcarm.load_robot("jr605")


@pytest.fixture(scope="module")
def circle_ref(robot):
    tr = paper_circle(8.0, cycles=2, dwell=0.1, hold_before=0.05)   # dt = 200 us
    return tr, joint_reference(robot, tr)


def test_fk_reproduces_path_and_orientation(robot, circle_ref):
    tr, ref = circle_ref
    assert isinstance(ref, JointReference)
    assert len(ref) == len(tr) and ref.dt == pytest.approx(2e-4)
    R0 = robot.fk(robot.q_home)[:3, :3]
    assert np.allclose(ref.q[0], robot.q_home, atol=1e-12)
    idx = np.arange(0, len(tr), 3)          # every third sample (knots and in-between)
    T = np.array([robot.fk(ref.q[k]) for k in idx])
    assert np.abs(np.linalg.norm(T[:, :3, 3] - tr.x[idx], axis=1)).max() < 1e-9
    assert np.abs(T[:, :3, :3] - R0).max() < 1e-9                    # orientation held
    assert np.allclose(ref.R, R0) and np.allclose(ref.x, tr.x)


def test_qd_qdd_consistent_with_q(robot, circle_ref):
    tr, ref = circle_ref
    dt = ref.dt
    qd_num = np.gradient(ref.q, dt, axis=0)
    qdd_num = np.gradient(ref.qd, dt, axis=0)
    vmax = np.abs(ref.qd).max()
    amax = np.abs(ref.qdd).max()
    assert vmax > 0.1 and amax > 1.0
    assert np.abs(qd_num - ref.qd)[1:-1].max() < 1e-5 * vmax
    assert np.abs(qdd_num - ref.qdd)[1:-1].max() < 1e-4 * amax
    # and with the Cartesian velocity through the Jacobian, at arbitrary samples
    for k in (1234, 2001, 3337, 7000):
        J = robot.jacobian(ref.q[k])
        assert np.allclose(J @ ref.qd[k], np.r_[tr.v[k], tr.w[k]], atol=1e-10)
        acc = J @ ref.qdd[k] + robot.jacobian_dot_qd(ref.q[k], ref.qd[k])
        assert np.allclose(acc, np.r_[tr.a[k], tr.alpha[k]], atol=1e-8)


def test_paper_circle_joint_motion(circle_ref):
    tr, ref = circle_ref
    assert np.abs(ref.qd[:, 3]).max() < 1e-9          # joint 4 stays at 0: the tool keeps pointing down without it
    assert np.abs(ref.qd).max() < 0.6
    assert np.all(np.abs(np.diff(ref.q, axis=0)).max(axis=0) < 2e-4)   # no branch jump
    # rest at each stop, back at the start configuration
    si = tr.stop_indices
    assert np.allclose(ref.q[si], ref.q[0], atol=1e-12)
    assert np.all(ref.qd[si] == 0)


def test_knot_spacing_does_not_change_result(robot):
    tr = paper_circle(4.0, dt=1e-3, hold_after=0.0)
    a = joint_reference(robot, tr, knot_every=1, use_newton=False)
    b = joint_reference(robot, tr, knot_every=5)
    assert np.abs(a.q - b.q).max() < 1e-10
    assert np.abs(a.qd - b.qd).max() < 1e-8


def test_refuse_out_of_reach(robot):
    big = circle_trajectory(PAPER_A, PAPER_A + [0.4, 0.4, 0], PAPER_A + [0.8, 0, 0], 0.2,
                            dt=1e-3)
    with pytest.raises(TrajectoryError, match=POINT + r": .*(singularity|workspace)"):
        joint_reference(robot, big)
    far = line_trajectory([1.5, 0, 0.3], [1.6, 0, 0.3], 0.1, dt=1e-3)
    with pytest.raises(TrajectoryError, match=POINT + r": out of the workspace"):
        joint_reference(robot, far)


def test_refuse_wrist_singularity(robot):
    # sweep joint 5 through 0 with the other joints fixed: an arc about axis 5 with the
    # orientation turning about the same axis; the wrist is singular at q5 = 0
    qa = robot.q_home + np.array([0, -0.2, 0.3, 0, 0.4 - math.pi / 2, 0])
    q0, qb = qa.copy(), qa.copy()
    q0[4], qb[4] = 0.0, -0.4
    Ta, T0, Tb = robot.fk(qa), robot.fk(q0), robot.fk(qb)
    tr = path_trajectory(Arc.through(Ta[:3, 3], T0[:3, 3], Tb[:3, 3]), 0.02,
                         R0=Ta[:3, :3], R1=Tb[:3, :3], dt=1e-3)
    with pytest.raises(TrajectoryError, match=POINT + r": too close to a singularity"):
        joint_reference(robot, tr, seed=qa)
    # the same sweep stopping short of the singularity is accepted
    qc = qa.copy()
    qc[4] = 0.2
    Tc = robot.fk(qc)
    qm = qa.copy()
    qm[4] = 0.3
    ok = path_trajectory(Arc.through(Ta[:3, 3], robot.fk(qm)[:3, 3], Tc[:3, 3]), 0.02,
                         R0=Ta[:3, :3], R1=Tc[:3, :3], dt=1e-3)
    ref = joint_reference(robot, ok, seed=qa)
    assert np.allclose(ref.q[-1], qc, atol=1e-9)


def test_refuse_joint_limit(robot):
    # an arc about the base axis from 150 to 190 deg: joint 1 must pass its 170 deg limit
    ang = np.radians([150.0, 170.0, 190.0])
    P = [np.array([0.3765 * math.cos(a), 0.3765 * math.sin(a), 0.331]) for a in ang]
    R0 = robot.fk(robot.q_home)[:3, :3]
    seed = robot.q_home.copy()
    seed[[0, 5]] = ang[0]
    tr = arc_trajectory(*P, 0.05, R0=R0, dt=1e-3)
    with pytest.raises(TrajectoryError, match=POINT + r": joint 1 at .* leaves its limits"):
        joint_reference(robot, tr, seed=seed)


def test_refuse_speed_limit(robot):
    with pytest.raises(TrajectoryError, match=POINT + r": joint \d speed .* exceeds its limit "
                       r"[\d.]+ rad/s"):
        joint_reference(robot, paper_circle(8.0, dt=1e-3), speed_margin=0.05)


def test_bad_options(robot):
    with pytest.raises(ConfigError, match="knot_every"):
        joint_reference(robot, paper_circle(2.0, dt=1e-3), knot_every=0)


@pytest.mark.parametrize("kind", ["quintic", "trapezoid"])
def test_joint_waypoints(robot, kind):
    W = np.array([robot.q_home, robot.q_home + 0.2, robot.q_home - 0.1])
    ref = joint_waypoints(W, [0.5, 0.8], dt=1e-3, kind=kind, hold_before=0.1, hold_after=0.1,
                          robot=robot)
    assert np.allclose(ref.q[0], W[0]) and np.allclose(ref.q[-1], W[-1])
    assert np.allclose(ref.q[100 + 500], W[1])
    assert ref.qd[0].max() == 0 and np.abs(ref.qd[-1]).max() == 0
    h = ref.dt
    assert np.abs(np.gradient(ref.q, h, axis=0) - ref.qd)[1:-1].max() < 1e-3
    assert np.abs(np.gradient(ref.qd, h, axis=0) - ref.qdd)[1:-1].max() < 0.2
    assert np.allclose(ref.x[0], robot.fk(W[0])[:3, 3])
    with pytest.raises(TrajectoryError, match="speed"):
        joint_waypoints(W, [0.01, 0.8], dt=1e-3, kind=kind, robot=robot)


def test_refuse_branch_jump(robot):
    class Flipper:
        """The real robot, except that its IK switches branch after 30 calls."""

        def __init__(self, r):
            self._r, self.calls = r, 0

        def __getattr__(self, name):
            return getattr(self._r, name)

        def ik(self, T, seed):
            self.calls += 1
            if self.calls < 30:
                return self._r.ik(T, seed)
            sols = self._r.ik_all(T)
            return max(sols, key=lambda q: np.abs(q - seed).max())

    with pytest.raises(TrajectoryError, match=POINT + r": IK branch jump on joint"):
        joint_reference(Flipper(robot), paper_circle(2.0, dt=1e-3), use_newton=False)


def test_trajectory_without_segments_is_refused(robot):
    from dataclasses import replace

    from adrcarm.traj import paper_circle

    bare = replace(paper_circle(8.0, dwell=0.1), segments=())
    with pytest.raises(TrajectoryError, match="segments cover"):
        joint_reference(robot, bare)


def test_arguments_that_are_not_a_robot_or_a_trajectory(robot):
    from adrcarm.errors import ConfigError

    with pytest.raises(ConfigError, match="traj = 'circle': a CartesianTrajectory"):
        joint_reference(robot, "circle")
    with pytest.raises(ConfigError, match="robot = 'jr605': a Robot"):
        joint_reference("jr605", paper_circle(2.0, dt=1e-3))
    with pytest.raises(ConfigError, match="seed"):
        joint_reference(robot, paper_circle(2.0, dt=1e-3), seed=[1.0, 2.0])


def test_speed_limit_names_joint_time_and_limit(robot):
    # a 5 % speed margin at w = 8: the first knot beyond it is refused with its time
    with pytest.raises(TrajectoryError, match=r"^t = \d+\.\d{6} s, tool point .* mm: joint \d speed "
                                              r"-?[\d.]+ rad/s exceeds its limit [\d.]+ rad/s"):
        joint_reference(robot, paper_circle(8.0, dt=1e-3), speed_margin=0.05)
