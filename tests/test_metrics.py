"""Metrics: joint/Cartesian/contour errors, start-up transient, repeatability (Eq. 39-40, ISO)."""

import math

import numpy as np
import pytest

from adrcarm import metrics
from adrcarm.metrics import TABLE3
from adrcarm.traj import Circle, Line, PAPER_A, PAPER_B, PAPER_C


def test_eq39_reproduces_table3_ti_within_rounding():
    r = metrics.repeatability(TABLE3.points_mm, TABLE3.commanded_mm)
    # printed to 0.001 mm: the recomputed value must round to within one unit of the last digit
    assert np.all(np.abs(r.t_i - TABLE3.t_mm) <= 0.0009 + 1e-12)
    assert np.all(np.abs(np.round(r.t_i, 3) - TABLE3.t_mm) <= 0.001 + 1e-12)


def test_eq40_on_table3_does_not_give_printed_delta():
    r = metrics.repeatability(TABLE3.points_mm, TABLE3.commanded_mm)
    # Eq. 40 (sample std of t_i, n - 1) gives ~0.0019 mm; the printed 0.0079 is the mean t_bar
    assert r.delta == pytest.approx(0.0018898, abs=2e-6)
    assert np.std(TABLE3.t_mm, ddof=1) == pytest.approx(0.0019841, abs=2e-6)
    assert r.t_mean == pytest.approx(TABLE3.delta_mm, abs=1e-4)
    assert abs(r.delta - TABLE3.delta_mm) > 0.005
    assert r.three_delta == pytest.approx(3 * r.delta)
    assert r.rp_iso == pytest.approx(0.013706, abs=2e-6)


def test_table3_in_metres():
    assert TABLE3.points.shape == (20, 3)
    assert np.allclose(TABLE3.points[0], [0.376505, 4e-6, 0.331008])


def test_iso_rp_hand_made():
    # four points on a square of half-side 1 around (1, 2, 3): barycentre at the centre,
    # every l_j = sqrt(2), S_l = 0 -> RP = sqrt(2); commanded point offset by (0, 0, 1) -> AP = 1
    c = np.array([1.0, 2.0, 3.0])
    P = c + np.array([[1, 1, 0], [1, -1, 0], [-1, 1, 0], [-1, -1, 0]], float)
    r = metrics.repeatability(P, c + [0, 0, 1])
    assert np.allclose(r.barycentre, c)
    assert r.rp_iso == pytest.approx(math.sqrt(2))
    assert r.accuracy_iso == pytest.approx(1.0)
    assert np.allclose(r.t_i, math.sqrt(3))
    assert r.delta == pytest.approx(0.0, abs=1e-15)
    # unequal distances: l = (1, 3) -> mean 2, S = sqrt(2) -> RP = 2 + 3 sqrt(2)
    P2 = np.array([[1.0, 0, 0], [-3.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0]])
    # barycentre (0,0,0); l = 1, 3, 1, 1 -> mean 1.5, S = 1
    r2 = metrics.repeatability(P2, [0, 0, 0])
    assert r2.rp_iso == pytest.approx(1.5 + 3 * 1.0)


def test_contour_error_circle_radial_offsets():
    c = Circle.through(PAPER_A, PAPER_B, PAPER_C)
    s = np.linspace(0, c.length, 50, endpoint=False)
    p = c.point(s)
    radial = (p - c.centre) / c.radius
    off = np.linspace(-1e-4, 1e-4, 50)
    pts = p + off[:, None] * radial
    ce = metrics.contour_error(pts, c)
    assert np.allclose(ce.distance, np.abs(off), atol=1e-15)
    assert ce.max_mm == pytest.approx(0.1)
    # off-plane offset h: distance h
    pts2 = p + 3e-5 * c.normal
    assert np.allclose(metrics.contour_error(pts2, c).distance, 3e-5, atol=1e-15)
    # generic polyline route agrees within the chord sag (r (1 - cos(pi/M)) ~ 2.5e-9 m)
    d_poly = metrics.contour_error(pts, c.polyline(2001)).distance
    assert np.allclose(d_poly, np.abs(off), atol=5e-9)


def test_contour_error_line():
    line = Line([0, 0, 0], [1, 0, 0])
    pts = np.array([[0.5, 0.1, 0.0], [2.0, 0.0, 0.0], [-1.0, 0.0, 1.0]])
    assert np.allclose(metrics.contour_error(pts, line).distance, [0.1, 1.0, math.sqrt(2)])


def test_joint_error_hand_made():
    t = np.linspace(0, 1, 1001)
    q_ref = np.column_stack([np.sin(t), np.zeros_like(t)])
    q = q_ref + np.column_stack([0.01 * np.ones_like(t), 0.002 * np.sin(2 * np.pi * t)])
    e = metrics.joint_error(q, q_ref)
    assert np.allclose(e.max_abs, [0.01, 0.002], rtol=1e-6)
    assert e.rms[0] == pytest.approx(0.01)
    assert e.rms[1] == pytest.approx(0.002 / math.sqrt(2), rel=2e-3)
    ew = metrics.joint_error(q, q_ref, t=t, t_from=0.2, t_to=0.3)
    assert ew.max_abs[1] == pytest.approx(0.002, rel=1e-5)  # sin peak at t = 0.25
    with pytest.raises(ValueError):
        metrics.joint_error(q, q_ref[:, :1])


def test_cartesian_error_points():
    x_ref = np.zeros((4, 3))
    x = np.array([[1e-3, 0, 0], [0, 2e-3, 0], [0, 0, 0], [0, 0, -1e-3]])
    ce = metrics.cartesian_error_points(x, x_ref)
    assert ce.max_mm == pytest.approx(2.0)
    assert ce.rms_mm == pytest.approx(math.sqrt((1 + 4 + 0 + 1) / 4))


def test_startup_transient():
    t = np.arange(0, 2, 1e-3)
    e = 1e-3 * np.exp(-t / 0.1) * (t >= 0.0)
    tr = metrics.startup_transient(t, e, t_ramp_end=0.25, band=1e-5)
    assert tr.max_during_ramp == pytest.approx(1e-3)
    assert tr.settling_time == pytest.approx(0.1 * math.log(100), abs=1.5e-3)
    assert metrics.startup_transient(t, np.ones_like(t), 0.25, 0.5).settling_time == math.inf
    assert metrics.startup_transient(t, 0 * t, 0.25, 0.5).settling_time == 0.0


def test_cartesian_error_from_encoders():
    import adrcarm
    from adrcarm.traj import joint_reference, paper_circle

    robot = adrcarm.load_robot("jr605")
    tr = paper_circle(8.0, dt=5e-3)
    ref = joint_reference(robot, tr)
    eta = robot.drives.eta
    y = ref.q * eta
    assert metrics.cartesian_error(robot, y, ref.x).max_mm < 1e-9
    # a measured joint-2 offset of 1e-4 rad moves the tool by |J[:3, 1]| * 1e-4 at the start
    dq = np.zeros(robot.n)
    dq[1] = 1e-4
    ce = metrics.cartesian_error(robot, (ref.q + dq) * eta, ref.x, stride=7)
    lever = np.linalg.norm(robot.jacobian(ref.q[0])[:3, 1])
    assert ce.error[0] == pytest.approx(lever * 1e-4, rel=1e-3)
    c = Circle.through(PAPER_A, PAPER_B, PAPER_C)
    pts = metrics.encoder_points(robot, y)
    assert metrics.contour_error(pts, c).max_mm < 1e-9
