"""fal, fhan and the tracking differentiator (Eq. 16-18)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adrcarm.control import TrackingDifferentiator, fal, fhan, fsg
from adrcarm.control.primitives import fal_slope, linear_zone_gain


def fhan_han_piecewise(x1, x2, r, h):
    """Han's older piecewise form of fhan (2008/2009), written independently (scalar)."""
    d = r * h
    d0 = h * d
    y = x1 + h * x2
    a0 = math.sqrt(d * d + 8.0 * r * abs(y))
    if abs(y) > d0:
        a = x2 + (a0 - d) / 2.0 * math.copysign(1.0, y)
    else:
        a = x2 + y / h
    if abs(a) > d:
        return -r * math.copysign(1.0, a)
    return -r * a / d


def test_fal_spot_values():
    assert fal(4.0, 0.5, 1.0) == pytest.approx(2.0)          # |e|^a sign(e)
    assert fal(-9.0, 0.5, 1.0) == pytest.approx(-3.0)
    assert fal(0.25, 0.5, 1.0) == pytest.approx(0.25)        # e / delta^(1-a), delta = 1
    assert fal(0.01, 0.5, 0.04) == pytest.approx(0.01 / 0.2)  # 0.04^0.5 = 0.2
    assert fal(0.0, 0.5, 0.1) == 0.0
    assert fal(3.0, 1.0, 0.5) == pytest.approx(3.0)
    assert fal(8.0, 0.25, 0.0) == pytest.approx(8.0 ** 0.25)  # delta = 0: pure power law
    v = fal(np.array([-4.0, 0.25, 4.0]), 0.5, np.array([1.0, 1.0, 1.0]))
    np.testing.assert_allclose(v, [-2.0, 0.25, 2.0])


def test_fhan_spot_values_by_hand():
    # x1 = 1, x2 = 0, r = 1, h = 0.1: d = 0.01, y = 1 > d, a = (sqrt(0.0801) - 0.01)/2 = 0.1365 > d
    assert fhan(1.0, 0.0, 1.0, 0.1) == pytest.approx(-1.0)
    # linear zone: x1 = 0.001, x2 = 0.01: a0 = 0.001, y = 0.002 < d, a = 0.003, fhan = -a/d = -0.3
    assert fhan(0.001, 0.01, 1.0, 0.1) == pytest.approx(-0.3)
    # both borders: x1 = d = 0.02 (r = 2, h = 0.1): a1 = 0.06, a2 = 0.02, a = 0.02 = d -> -r
    assert fhan(0.02, 0.0, 2.0, 0.1) == pytest.approx(-2.0)
    assert fhan(0.0, 0.0, 5.0, 0.01) == 0.0


def test_fhan_equals_han_piecewise_form():
    rng = np.random.default_rng(1)
    for _ in range(3000):
        r = 10 ** rng.uniform(-1, 7)
        h = 10 ** rng.uniform(-5, -1)
        scale = r * h * h * 10 ** rng.uniform(-2, 3)
        x1 = rng.normal() * scale
        x2 = rng.normal() * scale / h
        ref = fhan_han_piecewise(x1, x2, r, h)
        assert fhan(x1, x2, r, h) == pytest.approx(ref, rel=1e-9, abs=1e-9 * r)


def test_td_update_equals_eq18_with_fhan():
    rng = np.random.default_rng(2)
    n = 500
    x1 = rng.normal(size=n) * rng.choice([1e-7, 1e-3, 1.0], n)
    x2 = rng.normal(size=n) * rng.choice([1e-3, 1.0, 30.0], n)
    v = rng.normal(size=n) * 1e-3
    td = TrackingDifferentiator(40.0, 2e-4, n)
    td.reset(x1, x2)
    fh = np.array([fhan_han_piecewise(a - b, c, 40.0, 2e-4) for a, b, c in zip(x1, v, x2)])
    td.update(v)
    np.testing.assert_allclose(td.x1, x1 + 2e-4 * x2, rtol=0, atol=1e-15)
    np.testing.assert_allclose(td.x2, x2 + 2e-4 * fh, rtol=0, atol=1e-12)


@given(e=st.floats(-1e3, 1e3), alpha=st.floats(0.05, 1.0), delta=st.floats(1e-4, 10.0))
@settings(max_examples=200, deadline=None)
def test_fal_odd(e, alpha, delta):
    assert fal(-e, alpha, delta) == -fal(e, alpha, delta)


@given(alpha=st.floats(0.05, 1.0), delta=st.floats(1e-4, 10.0), eps=st.floats(1e-9, 1e-6))
@settings(max_examples=200, deadline=None)
def test_fal_continuous_at_delta(alpha, delta, eps):
    inside = fal(delta * (1 - eps), alpha, delta)
    outside = fal(delta * (1 + eps), alpha, delta)
    target = delta**alpha
    assert abs(inside - target) <= 2 * eps * target + 1e-15
    assert abs(outside - target) <= 2 * eps * target + 1e-15


@given(x1=st.floats(-1e2, 1e2), x2=st.floats(-1e3, 1e3), r=st.floats(1.0, 1e6),
       h=st.floats(1e-5, 1e-2))
@settings(max_examples=300, deadline=None)
def test_fhan_odd_and_bounded(x1, x2, r, h):
    a = fhan(x1, x2, r, h)
    assert fhan(-x1, -x2, r, h) == pytest.approx(-a, rel=1e-12, abs=1e-12 * r)
    assert abs(a) <= r * (1 + 1e-12)


def test_td_step_time_optimal_no_overshoot():
    r, A, h = 40.0, 1.0, 2e-4
    td = TrackingDifferentiator(r, h, 1)
    td.reset(0.0, 0.0)
    T = 2 * math.sqrt(A / r)          # bang-bang: accelerate r for T/2, brake r for T/2
    x = []
    for k in range(int(1.5 * T / h)):
        td.update(np.array([A]))
        x.append(td.x1[0])
    x = np.array(x)
    assert x.max() <= A * (1 + 1e-6)                      # no overshoot
    k_arrive = int(np.argmax(np.abs(x - A) < 1e-4 * A))
    assert k_arrive * h == pytest.approx(T, rel=0.02)
    assert abs(x[int(0.5 * T / h)] - A / 2) < 0.01        # half way at T/2


@pytest.mark.parametrize("r,c", [(40.0, 10.0), (400.0, 20.0)])
def test_td_ramp_lag_c2_over_2r(r, c):
    h = 2e-4
    td = TrackingDifferentiator(r, h, 1)
    td.reset(0.0, c)
    for k in range(25000):                      # 5 s, many times c/r
        v = c * k * h
        td.update(np.array([v]))
    assert td.x2[0] == pytest.approx(c, rel=1e-5)
    assert v - td.x1[0] == pytest.approx(c * c / (2 * r), abs=c * h)


def test_td_linear_zone_instants():
    """With c < r h0 the TD is dead-beat: x1 = previous sample, x1 + h0 x2 = current sample."""
    h = 2e-4
    td = TrackingDifferentiator(1e6, h, 1)
    td.reset(0.0, 0.0)
    a = 300.0
    for k in range(3000):
        v = 0.5 * a * (k * h) ** 2 + 10.0 * k * h
        td.update(np.array([v]))
    vp = 0.5 * a * ((k - 1) * h) ** 2 + 10.0 * (k - 1) * h
    assert td.x1[0] == pytest.approx(vp, abs=1e-9)
    assert td.x1[0] + h * td.x2[0] == pytest.approx(v, abs=1e-9)
    assert td.x2[0] == pytest.approx(a * (k - 0.5) * h + 10.0, rel=1e-9)   # velocity at t_{k-1/2}


def test_td_vectorised_channels_independent():
    td = TrackingDifferentiator(np.array([40.0, 4000.0]), 2e-4, 2)
    td.reset(np.zeros(2))
    for _ in range(100):
        td.update(np.array([1.0, -1.0]))
    assert td.x1[0] > 0 and td.x1[1] < 0
    assert abs(td.x1[1]) > abs(td.x1[0])


def test_td_steps_equal_eq18_with_han_piecewise_fhan_per_channel_r():
    """Five compiled Eq. 18 steps against the same steps written here with the independent
    piecewise fhan, each channel with its own r (no second copy of the TD in the library)."""
    rng = np.random.default_rng(5)
    n = 400
    x1 = rng.normal(size=n) * rng.choice([1e-7, 1e-3, 1.0], n)
    x2 = rng.normal(size=n) * rng.choice([1e-3, 1.0, 30.0], n)
    v = rng.normal(size=n) * 1e-3
    r = 10 ** rng.uniform(0, 7, n)
    h = 2e-4
    td = TrackingDifferentiator(r, h, n)
    td.reset(x1, x2)
    a, b = x1.copy(), x2.copy()
    for _ in range(5):
        td.update(v)
        fh = np.array([fhan_han_piecewise(a[j] - v[j], b[j], r[j], h) for j in range(n)])
        a, b = a + h * b, b + h * fh
    np.testing.assert_allclose(td.x1, a, rtol=1e-12, atol=1e-15)
    assert np.all(np.abs(td.x2 - b) <= 1e-9 * (np.abs(b) + r * h))


@given(e_frac=st.floats(-1.0, 1.0).filter(lambda x: abs(x) > 1e-6), alpha=st.floats(0.05, 1.0),
       delta=st.floats(1e-6, 10.0))
def test_fal_slope_is_fal_over_e_in_the_linear_zone(e_frac, alpha, delta):
    """The slope the stability rules and the analysis models use is fal's own in |e| <= delta
    (Eq. 16's lower branch e / delta^(1 - alpha)), and 1 for the linear fal."""
    e = e_frac * delta
    assert fal_slope(alpha, delta) == pytest.approx(float(fal(e, alpha, delta)) / e, rel=1e-12)
    assert fal_slope(1.0, delta) == 1.0


def test_fsg_is_one_inside_zero_outside_and_half_on_the_border():
    """Eq. 17's switch [sign(x + d) - sign(x - d)] / 2, which fhan evaluates."""
    x = np.array([-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0])
    np.testing.assert_array_equal(fsg(x, 1.0), [0.0, 0.5, 1.0, 1.0, 1.0, 0.5, 0.0])
    assert fsg(0.3, 0.0) == 0.0


def test_linear_zone_gain_by_hand_and_as_the_slope_of_beta_fal():
    """beta delta^(alpha-1) by hand, and the secant of beta fal(e) across zero inside |e| <= delta."""
    assert linear_zone_gain(100.0, 0.5, 0.01) == pytest.approx(1000.0, rel=1e-15)   # 100 / 0.1
    assert linear_zone_gain(6.0, 0.25, 16.0) == pytest.approx(6.0 / 8.0, rel=1e-15)  # 16^-0.75
    assert linear_zone_gain(7.5, 1.0, 3.0) == 7.5                                     # linear term
    beta = np.array([2.0, 50.0, 4000.0])
    alpha = np.array([0.5, 0.25, 0.75])
    delta = np.array([1e-3, 0.2, 1.0])
    e = 0.5 * delta
    secant = beta * (fal(e, alpha, delta) - fal(-e, alpha, delta)) / (2 * e)
    np.testing.assert_allclose(linear_zone_gain(beta, alpha, delta), secant, rtol=1e-13)


def test_fal_linear_is_bitwise_the_power_law_at_alpha_one():
    """alpha = 1 skips the power: the numbers are those of Eq. 16's ``e max(|e|, delta)^0``."""
    e = np.array([0.0, -0.0, 1e-300, -3e-7, 0.25, -7.5, 1e300, np.inf, -np.inf])
    for delta in (0.0, 1e-4, 1.0):
        m = np.maximum(np.abs(e), delta)
        with np.errstate(invalid="ignore"):
            want = np.where(m > 0.0, e * np.power(m, 0.0), 0.0)
        got = fal(e, 1.0, delta)
        assert got.view(np.int64).tolist() == want.view(np.int64).tolist()
