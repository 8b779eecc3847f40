"""Every path kind of a scenario file builds the reference it names (checked through FK)."""

import numpy as np
import pytest

from adrcarm.scenario import execute_run, load_scenario_dict, resolve
from adrcarm.scenario.run import trajectory

A = [0.3765, 0.0, 0.331]
B = [0.4165, 0.03, 0.311]
C = [0.4265, -0.02, 0.331]


def _spec(path: dict, **top):
    d, src = load_scenario_dict("circle")
    d = dict(d, path=path, **top)
    return resolve(d, src).runs()[0]


def _fk(spec, ref, every=50):
    robot = spec.load_robot()
    return np.array([robot.fk(q)[:3, 3] for q in ref.q[::every]])


def test_line_reference_stays_on_the_segment_and_ends_at_its_end():
    spec = _spec({"kind": "line", "start": A, "end": B, "speed": 0.05})
    cart, ref, path = trajectory(spec)
    x = _fk(spec, ref)
    a, b = np.array(A), np.array(B)
    u = (b - a) / np.linalg.norm(b - a)
    off = (x - a) - np.outer((x - a) @ u, u)          # distance to the line, by hand
    assert np.abs(off).max() < 1e-9
    np.testing.assert_allclose(spec.load_robot().fk(ref.q[-1])[:3, 3], b, atol=1e-9)
    assert ref.t[-1] == pytest.approx(cart.t[-1])


def test_arc_reference_stays_on_the_circle_through_its_three_points():
    spec = _spec({"kind": "arc", "start": A, "via": B, "end": C, "speed": 0.05})
    _, ref, path = trajectory(spec)
    x = _fk(spec, ref)
    centre, radius = path.centre, path.radius
    r = np.linalg.norm(x - centre, axis=1)
    assert np.abs(r - radius).max() < 1e-9
    for p in (A, B, C):                                # the circle passes through all three points
        assert np.linalg.norm(np.array(p) - centre) == pytest.approx(radius, abs=1e-12)


def test_sequence_stops_at_each_corner():
    spec = _spec({"kind": "sequence", "start": A, "speed": 0.05, "dwell": 0.1,
                  "segments": [{"kind": "line", "end": B}, {"kind": "line", "end": C}]})
    cart, ref, _ = trajectory(spec)
    assert len(cart.moves) == 2
    robot = spec.load_robot()
    k = cart.moves[0].k1
    np.testing.assert_allclose(robot.fk(ref.q[k])[:3, 3], B, atol=1e-9)
    assert np.abs(ref.qd[k]).max() < 1e-9                 # at rest at the corner


def test_joint_waypoints_are_reached_and_a_short_run_tracks_them():
    q0 = [0.0, -np.pi / 2, 0.0, 0.0, np.pi / 2, 0.0]
    q1 = [0.2, -1.4, 0.1, 0.1, 1.4, 0.2]
    spec = _spec({"kind": "joint", "waypoints": [q0, q1], "durations": 0.6, "hold_after": 0.1},
                 controllers={"adrc": {}})
    _, ref, path = trajectory(spec)
    assert path is None
    np.testing.assert_allclose(ref.q[0], q0)
    np.testing.assert_allclose(ref.q[-1], q1)
    out = execute_run(spec)
    assert out.status == "ok" and 0 < out.metrics.cartesian_max_error_mm < 0.1
    assert max(out.metrics.joint_max_error_rad) < 1e-3
