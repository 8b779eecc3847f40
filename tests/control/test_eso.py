"""Extended state observers: Eq. 27/35 bounds, pole placement, timing of the estimates."""

import numpy as np
import pytest

from adrcarm.control import DiscreteESO, EulerESO, FirstOrderESO, LinearESO, euler_stable


def test_nonlinear_first_order_eso_inside_eq35_bounds():
    """Plant x' = w(t) + u, |dw/dt| <= omega0; pure power-law gains (Eq. 33) with alpha1 = alpha2.

    Eq. 35 (n = 1): |z1 - x| < (omega0/beta02)^(1/alpha2), |z2 - w| < beta01 (omega0/beta02)^(alpha1/alpha2).
    """
    h = 4e-5
    b1, b2, alpha = 60.0, 400.0, 0.5
    W, Om = 2.0, 5.0
    omega0 = W * Om
    eso = EulerESO(h, [b1, b2], [alpha, alpha], [1e-9, 1e-9], n=1)
    x = 0.3
    eso.reset(np.array([0.0]))
    e1, e2 = [], []
    N = int(3.0 / h)
    for k in range(N):
        t = k * h
        w = 1.0 + W * np.sin(Om * t)
        u = np.cos(3 * t)
        eso.correct(np.array([x]))
        if t > 1.5:
            e1.append(eso.z[0, 0] - x)
            e2.append(eso.z[1, 0] - w)
        eso.predict(np.array([u]))
        # exact integral of x' = w + u over [t, t+h]
        x += (1.0 * h - W / Om * (np.cos(Om * (t + h)) - np.cos(Om * t))
              + (np.sin(3 * (t + h)) - np.sin(3 * t)) / 3)
    bound1 = (omega0 / b2) ** (1 / alpha)
    bound2 = b1 * (omega0 / b2) ** (alpha / alpha)
    e1, e2 = np.abs(e1), np.abs(e2)
    assert e1.max() < bound1
    assert e2.max() < bound2
    assert e1.max() > 0.05 * bound1          # the bound is not vacuous here


def test_eq27_first_order_power_feedback():
    """Lemma 1: x' = w + u, u = -k fal(x, a, delta) (Eq. 26 outside the tiny linear zone),
    |w| <= w0 -> |x| <= (w0/k)^(1/a)."""
    from adrcarm.control import fal

    h, k, a, w0 = 1e-5, 50.0, 0.5, 2.0
    x, xs = 1.0, []
    for i in range(int(2.0 / h)):
        t = i * h
        w = w0 * np.sin(7 * t)
        x += h * (w - k * float(fal(x, a, 1e-9)))
        if t > 1.0:
            xs.append(abs(x))
    assert max(xs) <= (w0 / k) ** (1 / a) * 1.01
    assert max(xs) > 0.3 * (w0 / k) ** (1 / a)


def _phi(h, order):
    if order == 1:
        return np.array([[1.0, h], [0.0, 1.0]])
    return np.array([[1.0, h, h * h / 2], [0.0, 1.0, h], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("order", [1, 2])
def test_exact_discrete_eso_poles(order):
    h, w = 2e-4, np.array([300.0, 1500.0, 4000.0])
    eso = DiscreteESO(h, w, order, n=3)
    Phi = _phi(h, order)
    C = np.zeros(order + 1)
    C[0] = 1.0
    for j in range(3):
        M = (np.eye(order + 1) - np.outer(eso.L[:, j], C)) @ Phi      # built here, not by the code
        coeffs = np.poly(M)
        np.testing.assert_allclose(coeffs, np.poly(np.full(order + 1, np.exp(-w[j] * h))),
                                   atol=1e-10)


def test_exact_discrete_eso_error_decay_by_simulation():
    """Error of the current estimator on an exactly simulated plant decays like p^k (double pole)."""
    h, w = 2e-4, 800.0
    eso = LinearESO(h, w, 1, n=1, form="exact")
    eso.reset(np.array([0.0]), 0.0)
    y, d = 0.01, 3.0
    errs = []
    for k in range(60):                 # p^60 = 7e-5: round-off stays far below the error
        eso.correct(np.array([y]))
        errs.append(eso.z[1, 0] - d)
        u = np.sin(0.01 * k)
        eso.predict(np.array([u]))
        y += h * (d + u)
    errs = np.array(errs)
    p = np.exp(-w * h)
    k = np.arange(len(errs))
    # e_k = (a + b k) p^k  ->  e_k / p^k is affine in k
    g = errs / p**k
    A = np.vstack([np.ones_like(k), k]).T
    coef, res, *_ = np.linalg.lstsq(A[5:], g[5:], rcond=None)
    np.testing.assert_allclose(A[5:] @ coef, g[5:], rtol=1e-6, atol=1e-9 * abs(g).max())
    assert abs(errs[-1]) < 1e-2 * abs(errs[1])


def test_exact_eso_estimate_is_for_t_k_after_correct():
    """After correct(y_k) the exact ESO's z1 is the filtered y at t_k; after predict it is t_{k+1}."""
    h = 2e-4
    eso = LinearESO(h, 1000.0, 1, 1, "exact")
    eso.reset(np.array([0.01]))          # start 0.01 off: correct() must pull z1 towards y
    eso.correct(np.array([0.0]))
    assert 0.0 <= eso.z[0, 0] < 0.01
    eso.reset(np.array([0.0]))
    y, c = 0.0, 5.0
    for k in range(2000):
        eso.correct(np.array([y]))
        z_now = eso.z[0, 0]
        eso.predict(np.array([c]))
        z_next = eso.z[0, 0]
        y += h * c
    assert z_now == pytest.approx(y - h * c, abs=1e-9)
    assert z_next == pytest.approx(y, abs=1e-9)


def test_euler_eso_linear_poles_and_timing():
    h, w = 2e-4, 1000.0
    eso = LinearESO(h, w, 1, 1, "euler")
    ev = np.linalg.eigvals(eso.error_matrix()[0])
    np.testing.assert_allclose(np.sort(ev.real), [1 - w * h] * 2, atol=1e-6)
    # Euler form: after predict(u_k) z1 is the estimate of y(t_{k+1}) (prior of the next sample)
    eso.reset(np.array([0.0]))
    y, c = 0.0, 5.0
    for k in range(3000):
        eso.correct(np.array([y]))
        z_prior = eso.z[0, 0]
        eso.predict(np.array([c]))
        y += h * c
    assert z_prior == pytest.approx(y - h * c, abs=1e-9)
    assert eso.z[0, 0] == pytest.approx(y, abs=1e-9)


def test_second_order_euler_eso_tracks_double_integrator():
    h = 2e-4
    from adrcarm.control import bandwidth_gains
    eso = EulerESO(h, bandwidth_gains(800.0, 2), [1, 1, 1], [1, 1, 1], n=1)
    eso.reset(np.array([0.0]))
    y, v, d = 0.0, 0.0, -40.0
    for k in range(5000):
        eso.correct(np.array([y]))
        u = 10 * np.sin(0.002 * k)
        eso.predict(np.array([u]))
        a = d + u
        y += v * h + 0.5 * a * h * h
        v += a * h
    assert eso.z[2, 0] == pytest.approx(d, abs=0.5)
    # the Euler model omits the h^2/2 term: a velocity bias of about |a| h / 2 = 0.004
    assert eso.z[1, 0] == pytest.approx(v, abs=0.01)


def test_table2_eso_gains_stable_and_unstable_refused():
    assert euler_stable(2e-3, [500.0, 5000.0], [1, 0.5], [1, 2e-3])[0]
    assert euler_stable(2e-4, [5000.0, 50000.0], [1, 0.5], [1, 2e-4])[0]
    # k1 = 2.2, k2 = 0.45: k1 - k2 < 2, still stable; k1 = 2.8: k1 - k2 = 2.35 > 2, unstable
    assert euler_stable(2e-3, [1100.0, 5000.0], [1, 0.5], [1, 2e-3])[0]
    assert not euler_stable(2e-3, [1400.0, 5000.0], [1, 0.5], [1, 2e-3])[0]
    with pytest.raises(ValueError):
        FirstOrderESO(2e-4, -1.0, 5.0, 1)
