"""Dynamics of the JR605 proxy and of the UR5 URDF: gravity, mass matrix, ID/FD, with_changes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from _rbt_util import Q0, ur5_urdf

G = 9.81


def test_gravity_at_q0_matches_hand_calculation(jr605):
    # At q0 the upper arm is vertical and axes 2 and 3 point along +y (world), through x = 0.
    # The holding torque about +y of a weight m at horizontal distance x is g_i = -m G x.
    # Horizontal (x) COM positions at q0 from jr605.toml's link masses and COMs (the table of
    # docs/robot-files.md, "jr605.toml: sources and assumptions") and the Table 1 geometry:
    #   link 2: y2 points along +x  -> x = 0.005 m         (COM (0.058, 0.005, -0.014) in frame 2)
    #   link 3: y3 points along +x  -> x = 0.060 m         (COM (0, 0.060, 0.012) in frame 3)
    #   link 4: z4 points along +x, origin at x = 0.3765 -> x = 0.3765 - 0.016
    #   link 5, link 6, payload: on the vertical line through the wrist centre, x = 0.3765
    m_x_3 = 2.95 * 0.060 + 0.50 * (0.3765 - 0.016) + (0.21 + 0.055 + 3.6) * 0.3765
    m_x_2 = 10.7 * 0.005 + m_x_3
    expected = np.array([0.0, -G * m_x_2, -G * m_x_3, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(jr605.gravity(Q0), expected, atol=1e-9)
    np.testing.assert_allclose(expected[1:3], [-18.3, -17.8], atol=0.05)   # docs/robot-files.md: -18.305, -17.780


def test_mass_matrix_diagonal_with_armature_matches_the_documented_values(jr605):
    M = jr605.mass_matrix(Q0)
    # docs/robot-files.md lists [1.722, 3.159, 0.944, 0.210, 0.228, 0.0125]; to two decimals,
    # within half a unit of the last digit
    np.testing.assert_allclose(np.diag(M), [1.72, 3.16, 0.94, 0.21, 0.23, 0.0125], atol=5e-3)
    np.testing.assert_allclose(M, M.T, atol=0)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    np.testing.assert_allclose(jr605.drives.armature,
                               [0.853, 1.300, 0.282, 0.158, 0.177, 0.0125], rtol=2e-3)
    np.testing.assert_allclose(M - np.diag(jr605.drives.armature),
                               (lambda A: np.triu(A) + np.triu(A, 1).T)(
                                   pin.crba(jr605.model, jr605.data, Q0)), atol=1e-12)


def test_inverse_forward_dynamics_round_trip(jr605):
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = rng.uniform(-2, 2, 6)
        qd = rng.normal(scale=0.05, size=6)   # inside the Stribeck/tanh region too
        qdd = rng.normal(size=6)
        tau = jr605.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(jr605.forward_dynamics(q, qd, tau), qdd, atol=1e-9)
        # the pieces add up as in the contract
        parts = (jr605.mass_matrix(q) @ qdd + jr605.coriolis(q, qd) + jr605.gravity(q)
                 + jr605.friction_joint.torque(qd)
                 + jr605.drives.eta * jr605.friction_motor.torque(jr605.drives.eta * qd))
        np.testing.assert_allclose(tau, parts, atol=1e-9)


def test_inverse_dynamics_rows_is_the_contract_on_every_row(jr605):
    # against pin.rnea on a copy of the model with the armature in it, plus the friction laws
    rng = np.random.default_rng(12)
    q, qd, qdd = rng.uniform(-2, 2, (40, 6)), rng.normal(scale=0.05, size=(40, 6)), rng.normal(size=(40, 6))
    tau = jr605.inverse_dynamics_rows(q, qd, qdd)
    m = pin.Model(jr605.model)
    m.armature = jr605.drives.armature
    d = m.createData()
    for k in range(len(q)):
        ref = (pin.rnea(m, d, q[k], qd[k], qdd[k]) + jr605.friction_joint.torque(qd[k])
               + jr605.drives.eta * jr605.friction_motor.torque(jr605.drives.eta * qd[k]))
        np.testing.assert_allclose(tau[k], ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(jr605.inverse_dynamics(q[k], qd[k], qdd[k]), tau[k])
    from adrcarm.errors import ConfigError
    with pytest.raises(ConfigError, match="qd.*shape"):
        jr605.inverse_dynamics_rows(q, qd[:-1], qdd)


def test_friction_model_and_derivative(jr605):
    f = jr605.friction_joint
    v = np.array([-0.5, -0.01, 0.0, 1e-4, 0.02, 2.0])
    expected = (f.coulomb + (f.static - f.coulomb) * np.exp(-(v / f.stribeck_velocity) ** 2)) \
        * np.tanh(v / f.smoothing_velocity) + f.viscous * v
    np.testing.assert_allclose(f.torque(v), expected, rtol=1e-14)
    h = 1e-8
    np.testing.assert_allclose(f.derivative(v), (f.torque(v + h) - f.torque(v - h)) / (2 * h),
                               rtol=1e-5, atol=1e-4)
    # stiction: peak near a few v_eps is above Coulomb, large speed is Coulomb + viscous
    assert np.all(f.torque(np.full(6, 5e-3)) > f.coulomb)
    np.testing.assert_allclose(f.torque(np.full(6, 10.0)), f.coulomb + 10 * f.viscous, rtol=1e-9)
    np.testing.assert_allclose(jr605.friction_derivative(v),
                               f.derivative(v) + jr605.drives.eta**2
                               * jr605.friction_motor.derivative(jr605.drives.eta * v), rtol=1e-12)


def test_with_changes_scales_what_it_says(jr605):
    q = Q0
    bare = jr605.with_changes(payload_mass=0.0)
    heavy = bare.with_changes(mass_scale=2.0)
    np.testing.assert_allclose(heavy.gravity(q), 2 * bare.gravity(q), atol=1e-12)
    for k in range(1, 7):
        assert heavy.model.inertias[k].mass == pytest.approx(2 * bare.model.inertias[k].mass)
        np.testing.assert_allclose(heavy.model.inertias[k].inertia, bare.model.inertias[k].inertia)
    rot = bare.with_changes(inertia_scale=[1, 1, 1, 1, 1, 3.0])
    np.testing.assert_allclose(rot.model.inertias[6].inertia, 3 * bare.model.inertias[6].inertia)
    np.testing.assert_allclose(rot.gravity(q), bare.gravity(q), atol=1e-12)
    fr = jr605.with_changes(friction_scale=0.5)
    np.testing.assert_allclose(fr.friction_joint.coulomb, 0.5 * jr605.friction_joint.coulomb)
    np.testing.assert_allclose(fr.friction_motor.viscous, 0.5 * jr605.friction_motor.viscous)
    jm = jr605.with_changes(J_m_scale=1.1)
    np.testing.assert_allclose(jm.drives.armature, 1.1 * jr605.drives.armature)
    np.testing.assert_allclose(np.diag(jm.mass_matrix(q) - jr605.mass_matrix(q)),
                               0.1 * jr605.drives.armature, atol=1e-12)
    # payload: 3.6 kg at the tool point, moved / changed
    assert jr605.model.inertias[6].mass == pytest.approx(0.055 + 3.6)
    light = jr605.with_changes(payload_mass=1.0, payload_com=[0.0, 0.0, 0.05])
    assert light.model.inertias[6].mass == pytest.approx(0.055 + 1.0)
    np.testing.assert_allclose(light.model.inertias[6].lever,
                               (0.055 * np.array([0, 0, 0.027]) + 1.0 * np.array([0, 0, 0.05]))
                               / 1.055, atol=1e-12)
    # the original is untouched
    np.testing.assert_allclose(jr605.gravity(q)[1], -18.3047, atol=1e-3)


def test_ur5_dynamics_equal_plain_pinocchio(ur5):
    ref_model = pin.buildModelFromUrdf(str(ur5_urdf()))
    ref_data = ref_model.createData()
    bare = ur5.with_changes(friction_scale=0.0, J_m_scale=0.0, payload_mass=0.0)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qd, qdd = rng.uniform(-2, 2, 6), rng.normal(size=6), rng.normal(size=6)
        np.testing.assert_allclose(bare.inverse_dynamics(q, qd, qdd),
                                   pin.rnea(ref_model, ref_data, q, qd, qdd), atol=1e-10)
        np.testing.assert_allclose(bare.gravity(q),
                                   pin.computeGeneralizedGravity(ref_model, ref_data, q),
                                   atol=1e-10)
        tau = ur5.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(ur5.forward_dynamics(q, qd, tau), qdd, atol=1e-9)
    # the drive file's payload (1 kg) is in the model
    assert ur5.model.inertias[6].mass == pytest.approx(ref_model.inertias[6].mass + 1.0)
