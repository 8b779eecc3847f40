"""Speed profiles: boundary conditions, bounds, analytic derivatives, short moves, bad input."""

import numpy as np
import pytest

from adrcarm.errors import ConfigError
from adrcarm.traj import SpeedProfile


@pytest.mark.parametrize("shape", ["quintic", "cubic"])
@pytest.mark.parametrize("kw", [dict(ramp_time=0.3), dict(a_max=0.5), dict(j_max=4.0),
                                dict(a_max=0.5, j_max=4.0)])
def test_rest_to_rest_bounds_and_derivatives(shape, kw):
    p = SpeedProfile.plan(0.125, 0.04, shape=shape, **kw)
    T = p.duration
    s0, sd0, sdd0, _ = p.evaluate(np.array([0.0, -1.0]))
    s1, sd1, sdd1, _ = p.evaluate(np.array([T, T + 1.0]))
    assert np.allclose(s0, 0) and np.allclose(sd0, 0) and np.allclose(sdd0, 0)
    assert np.allclose(s1, 0.125, atol=1e-15) and np.allclose(sd1, 0) and np.allclose(sdd1, 0)
    t = np.linspace(0, T, 400001)
    s, sd, sdd, sddd = p.evaluate(t)
    assert np.all(np.diff(s) >= -1e-17)              # monotone
    assert sd.max() <= p.v_peak * (1 + 1e-12) and sd.min() >= 0
    assert np.abs(sdd).max() <= p.a_peak * (1 + 1e-9)
    assert np.abs(sddd).max() <= p.j_peak * (1 + 1e-9)
    if "a_max" in kw:
        assert p.a_peak <= kw["a_max"] * (1 + 1e-12)
    if "j_max" in kw:
        assert p.j_peak <= kw["j_max"] * (1 + 1e-12)
    # analytic derivatives agree with finite differences of the lower order
    h = t[1] - t[0]
    assert np.abs(np.gradient(s, h) - sd)[1:-1].max() < 1e-8
    assert np.abs(np.gradient(sd, h) - sdd)[1:-1].max() < 1e-4 * p.a_peak
    inner = np.ones_like(t, dtype=bool)
    if shape == "cubic":  # jerk jumps at the breakpoints: skip their neighbourhood
        for b in p.breakpoints:
            inner &= np.abs(t - b) > 3 * h
    assert np.abs(np.gradient(sdd, h) - sddd)[1:-1][inner[1:-1]].max() < 1e-3 * p.j_peak
    # cruise at the requested speed
    assert p.v_peak == pytest.approx(0.04)
    mid = (t > p.ramp_time) & (t < p.ramp_time + p.cruise_time)
    assert np.allclose(sd[mid], 0.04)


def test_quintic_jerk_continuous():
    p = SpeedProfile.plan(0.1, 0.05, ramp_time=0.2)
    for b in p.breakpoints:
        j = p.evaluate(np.array([b - 1e-9, b + 1e-9]))[3]
        assert abs(j[1] - j[0]) < 1e-5 * p.j_peak


@pytest.mark.parametrize("kw", [dict(ramp_time=0.5), dict(a_max=0.2), dict(j_max=1.0)])
def test_short_length_lowers_peak_speed(kw):
    p = SpeedProfile.plan(0.005, 1.0, **kw)
    assert p.v_peak < 1.0
    assert p.cruise_time == pytest.approx(0.0, abs=1e-12)
    t = np.linspace(0, p.duration, 10001)
    s, sd, sdd, sddd = p.evaluate(t)
    assert s[-1] == pytest.approx(0.005)
    assert sd.max() == pytest.approx(p.v_peak, rel=1e-6)
    if "a_max" in kw:
        assert np.abs(sdd).max() <= 0.2 * (1 + 1e-9)
    if "j_max" in kw:
        assert np.abs(sddd).max() <= 1.0 * (1 + 1e-9)


@pytest.mark.parametrize("kw,key", [
    (dict(length=0.0, v_cruise=1, ramp_time=1), "length"),
    (dict(length=1, v_cruise=-1, ramp_time=1), "v_cruise"),
    (dict(length=1, v_cruise=1, ramp_time=float("nan")), "ramp_time"),
    (dict(length=1, v_cruise=1), "ramp_time"),
    (dict(length=1, v_cruise=1, ramp_time=1, a_max=1), "ramp_time"),
    (dict(length=1, v_cruise=1, ramp_time=1, shape="sine"), "shape"),
    (dict(length=1, v_cruise=1, j_max="x"), "j_max"),
])
def test_bad_parameters(kw, key):
    with pytest.raises(ConfigError, match=key):
        SpeedProfile.plan(**kw)
