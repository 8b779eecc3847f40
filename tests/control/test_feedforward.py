"""Feedforward table (Eq. 8-11) and b0 from the nominal robot."""

import numpy as np
import pytest

from adrcarm.control import feedforward_current, nominal_b0
from adrcarm.errors import ConfigError
from adrcarm.traj.reference import JointReference

from plants import FakeRobot


def test_feedforward_modes_on_fake_robot():
    t = np.arange(5) * 2e-4
    qdd = np.array([[0.0], [1.0], [2.0], [-1.0], [0.0]])
    ref = JointReference(t=t, q=np.zeros((5, 1)), qd=np.zeros((5, 1)), qdd=qdd)
    rob = FakeRobot(1, eta=80.0, k_m=0.3, J_m=1e-4, J_extra=1e-4, g=2.0)
    full = feedforward_current(rob, ref, "full")
    expected = (80.0**2 * 2e-4 * qdd[:, 0] + 2.0) / (80.0 * 0.3)
    np.testing.assert_allclose(full[:, 0], expected)
    np.testing.assert_allclose(feedforward_current(rob, ref, "gravity")[:, 0], 2.0 / 24.0)
    assert np.all(feedforward_current(rob, ref, "off") == 0)
    with pytest.raises(ConfigError):
        feedforward_current(rob, ref, "fast")


def test_b0_rotor_and_rotor_plus_link():
    rob = FakeRobot(1, eta=80.0, k_m=0.3, J_m=1e-4, J_extra=3e-4)
    assert nominal_b0(rob, 0.95)[0] == pytest.approx(0.95 * 0.3 / 1e-4)
    assert nominal_b0(rob, 1.0, "rotor+link")[0] == pytest.approx(0.3 / 4e-4)


def test_feedforward_on_jr605_at_rest_is_the_gravity_current():
    """At rest at q0 the feedforward current is the gravity torque over eta k_m, the torque by hand
    being [0, -18.305, -17.780, 0, 0, 0] N m (tests/robot/test_dynamics.py works it out; listed in
    docs/robot-files.md); with motion it adds inertia and friction."""
    import adrcarm

    rob = adrcarm.load_robot("jr605")
    q0 = np.asarray(rob.q_home, float)
    t = np.arange(3) * 2e-4
    Q = np.tile(q0, (3, 1))
    rest = JointReference(t=t, q=Q, qd=np.zeros_like(Q), qdd=np.zeros_like(Q))
    ff = feedforward_current(rob, rest, "full")
    g_hand = np.array([0.0, -18.3, -17.8, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(ff[1] * rob.drives.eta * rob.drives.k_m, g_hand, atol=0.1)
    np.testing.assert_allclose(feedforward_current(rob, rest, "gravity"), ff, atol=1e-12)
    # accelerating joint 1 alone (vertical axis, no gravity): I = M11 qdd / (eta k_m) + friction
    QDD = np.zeros_like(Q)
    QDD[:, 0] = 1.0
    moving = JointReference(t=t, q=Q, qd=np.zeros_like(Q), qdd=QDD)
    i1 = feedforward_current(rob, moving, "full")[1, 0] * rob.drives.eta[0] * rob.drives.k_m[0]
    assert i1 == pytest.approx(1.72, abs=0.02)  # M11 with the rotor's armature: 1.722 kg m^2 (docs/robot-files.md)


def test_b0_of_the_jr605_is_eq13_from_pinocchios_mass_matrix():
    """Eq. 13, b0 = zeta k_m / J, with J = J_m (the paper) or the inertia the motor sees at
    q_home, (M_ii + eta^2 J_m) / eta^2, M from Pinocchio's CRBA on the robot's model."""
    import pinocchio as pin

    from adrcarm import load_robot

    rob = load_robot("jr605")
    d = rob.drives
    zeta = np.array([0.95, 0.95, 0.98, 0.98, 0.98, 0.99])
    np.testing.assert_allclose(nominal_b0(rob, zeta), zeta * d.k_m / d.J_m, rtol=1e-15)
    M = pin.crba(rob.model, rob.model.createData(), np.asarray(rob.q_home, float))
    J = (np.diag(M) + d.eta**2 * d.J_m) / d.eta**2
    np.testing.assert_allclose(nominal_b0(rob, zeta, "rotor+link"), zeta * d.k_m / J, rtol=1e-12)
