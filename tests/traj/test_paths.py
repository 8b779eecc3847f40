"""Paths: circle through three points (the paper's), arcs, lines, sequences."""

import math

import numpy as np
import pytest

from adrcarm.errors import TrajectoryError
from adrcarm.traj import (Arc, Circle, Line, PAPER_A, PAPER_B, PAPER_C, PAPER_CENTRE,
                          PathSequence, circle_through)


def test_paper_circle_centre_radius_normal():
    c = Circle.through(PAPER_A, PAPER_B, PAPER_C)
    assert np.allclose(c.centre, [0.3965, 0.0, 0.331], atol=1e-15)
    assert np.allclose(c.centre, PAPER_CENTRE, atol=1e-15)
    assert not np.allclose(c.centre, PAPER_B)      # the paper's printed O = B is a typo
    assert c.radius == pytest.approx(0.020, abs=1e-15)
    assert c.length == pytest.approx(2 * math.pi * 0.02)
    # A -> B -> C is clockwise seen from above: the rotation axis is -z
    assert np.allclose(c.normal, [0, 0, -1])


def test_paper_circle_visit_order():
    c = Circle.through(PAPER_A, PAPER_B, PAPER_C)
    assert np.allclose(c.point(0.0)[0], PAPER_A, atol=1e-15)
    assert np.allclose(c.point(c.length / 4)[0], PAPER_B, atol=1e-15)
    assert np.allclose(c.point(c.length / 2)[0], PAPER_C, atol=1e-15)
    assert np.allclose(c.point(c.length)[0], PAPER_A, atol=1e-15)
    # the first step from A goes towards +y (B side), and the signed area in xy is negative
    p = c.polyline(1001)
    assert p[1, 1] > 0
    area_z = 0.5 * np.sum(p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1])
    assert area_z == pytest.approx(-math.pi * 0.02**2, rel=1e-5)


def test_circle_derivatives_and_curvature():
    c = Circle.through([1, 0, 0], [0, 1, 0.5], [-1, 0.2, 0.3])
    s = np.linspace(0, c.length, 20001)
    p, dp, ddp = c.evaluate(s)
    h = s[1] - s[0]
    assert np.allclose(np.linalg.norm(dp, axis=1), 1)
    assert np.allclose(np.gradient(p, h, axis=0)[1:-1], dp[1:-1], atol=1e-7)
    assert np.allclose(np.gradient(dp, h, axis=0)[1:-1], ddp[1:-1], atol=1e-6)
    assert np.allclose(np.linalg.norm(ddp, axis=1), 1 / c.radius)
    assert np.allclose(np.linalg.norm(p - c.centre, axis=1), c.radius)


def test_circle_through_general_and_orientation():
    rng = np.random.default_rng(1)
    for _ in range(20):
        A, B, C = rng.normal(size=(3, 3))
        centre, n, r = circle_through(A, B, C)
        for P in (A, B, C):
            assert np.linalg.norm(P - centre) == pytest.approx(r)
        arc = Arc.through(A, B, C)
        assert np.allclose(arc.end, C)
        assert 0 < arc.angle_of(B) < arc.angle
        # the normal is a unit vector orthogonal to the plane of the three points, oriented so that
        # A -> B -> C turns counter-clockwise about it (right-hand rule, a hand check)
        assert np.linalg.norm(arc.normal) == pytest.approx(1.0)
        assert abs(np.dot(arc.normal, B - A)) < 1e-9 and abs(np.dot(arc.normal, C - A)) < 1e-9
        turn = np.dot(np.cross(A - centre, B - centre), arc.normal)
        assert np.sign(turn) == np.sign(np.pi - arc.angle_of(B))


def test_collinear_points_refused():
    with pytest.raises(TrajectoryError, match="collinear"):
        circle_through([0, 0, 0], [1, 0, 0], [2, 0, 0])


def test_arc_distance_and_line():
    arc = Arc.through([1, 0, 0], [0, 1, 0], [-1, 0, 0])   # upper half circle, radius 1
    assert arc.angle == pytest.approx(math.pi)
    d = arc.distance([[0, 2, 0], [0, -2, 0], [0, 0.5, 0], [2, 0, 1]])
    assert np.allclose(d, [1, math.sqrt(5), 0.5, math.sqrt(2)])
    line = Line([0, 0, 0], [0, 0, 2])
    p, dp, ddp = line.evaluate([1.0])
    assert np.allclose(p, [[0, 0, 1]]) and np.allclose(dp, [[0, 0, 1]]) and np.all(ddp == 0)
    with pytest.raises(TrajectoryError, match="zero length"):
        Line([1, 1, 1], [1, 1, 1])


def test_sequence():
    seq = PathSequence([Line([0, 0, 0], [1, 0, 0]), Arc.through([1, 0, 0], [2, 1, 0], [3, 0, 0]),
                        Line([3, 0, 0], [3, -1, 0])])
    assert seq.length == pytest.approx(2 + math.pi)
    assert np.allclose(seq.point([0.5, 1 + math.pi / 2, 2 + math.pi]),
                       [[0.5, 0, 0], [2, 1, 0], [3, -1, 0]])
    assert seq.distance([[2, 0, 0]])[0] == pytest.approx(1.0)
    with pytest.raises(TrajectoryError, match="piece 1"):
        PathSequence([Line([0, 0, 0], [1, 0, 0]), Line([1, 0, 1e-3], [2, 0, 0])])
