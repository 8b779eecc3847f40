"""The current loop's quadrature: the impulse a one-tick current step gives the joint, and the
mean and end current of a substep against an ODE solver."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import adrcarm
from adrcarm.plant import Plant, PlantConfig, kernels


@pytest.fixture(scope="module")
def robot():
    return adrcarm.load_robot("jr605")


def impulse_ratio(robot, integrator, substeps, current_loop, dt=2e-4, di=0.5):
    """The generalised impulse a current step of ``di`` A over one tick gives the frictionless
    rigid arm, ``(M + J_a) (v_step - v_hold)``, over the ideal one, ``eta K_m`` times the
    integral of the current's change (``di dt`` for an ideal loop, ``di (dt - (1 - exp(-w dt)) /
    w)`` for the first-order one at ``w = omega_c``), per joint."""
    out = []
    for extra in (0.0, di):
        p = Plant(robot, PlantConfig(elastic=False, friction=False, current_loop=current_loop,
                                     substeps=substeps, integrator=integrator))
        p.reset(robot.q_home)
        q0 = p.q.copy()
        p.step(p.i + extra, 0.0, dt)
        out.append(p.qd.copy())
    wc = np.asarray(robot.drives.current_bandwidth, float)
    ideal = di * (dt - (1 - np.exp(-wc * dt)) / wc) if current_loop else di * dt * np.ones(robot.n)
    kt = robot.drives.eta * robot.drives.k_m
    return robot.mass_matrix(q0) @ (out[1] - out[0]) / (kt * ideal)


@pytest.mark.parametrize("substeps", [1, 2, 4])
@pytest.mark.parametrize("current_loop", [False, True])
def test_a_one_tick_current_step_delivers_its_whole_impulse(robot, substeps, current_loop):
    # the frozen scheme: M and the bias of the tick's start, the same in both runs, so the
    # impulse is exact to round-off -- 1.00 at every substep count, ideal loop or first order
    r = impulse_ratio(robot, "frozen", substeps, current_loop)
    np.testing.assert_allclose(r, 1.0, rtol=1e-9)


def test_the_default_scheme_lags_the_ideal_loop_by_a_substep(robot):
    # what the frozen scheme corrects: "aba" takes the first substep's torque from the previous
    # tick's current, so an ideal loop's step delivers (nsub - 1) / nsub of its impulse
    for nsub in (1, 2, 4):
        r = impulse_ratio(robot, "aba", nsub, False)
        np.testing.assert_allclose(r, (nsub - 1) / nsub, atol=1e-6)


def _ode(i0, i_a, i_b, f, w, h):
    """The first-order loop with a command switching at ``f h``, by an ODE solver: (mean, end)."""
    rhs = lambda t, y: [w * ((i_a if t < f * h else i_b) - y[0]), y[0]]
    sol = solve_ivp(rhs, (0.0, h), [i0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14,
                    t_eval=[h], first_step=h * 1e-4, max_step=h / 200)
    return sol.y[1, -1] / h, sol.y[0, -1]


@pytest.mark.parametrize("f", [0.0, 0.3, 1.0])
@pytest.mark.parametrize("x", [0.05, 1.3, 8.0])
def test_mean_and_end_current_of_a_substep_match_an_ode_solver(f, x):
    h = 4e-5
    w = x / h
    i0, i_a, i_b = 0.2, -1.1, 2.5
    mean, end = kernels.current_quadrature_switch(i0, i_a, i_b, f, x)
    m_ref, e_ref = _ode(i0, i_a, i_b, f, w, h)
    assert mean == pytest.approx(m_ref, rel=1e-7, abs=1e-9)
    assert end == pytest.approx(e_ref, rel=1e-7, abs=1e-9)
    if f == 1.0:  # one command over the substep: current_quadrature itself
        decay, phi = kernels.current_decay(x)
        assert kernels.current_quadrature(i0, i_a, decay, phi) == pytest.approx((m_ref, e_ref), rel=1e-7)


def test_an_ideal_loop_switches_at_once():
    mean, end = kernels.current_quadrature_switch(0.2, -1.0, 3.0, 0.25, np.inf)
    assert mean == pytest.approx(0.25 * -1.0 + 0.75 * 3.0) and end == 3.0
    assert kernels.current_quadrature(0.2, 3.0, *kernels.current_decay(np.inf)) == (3.0, 3.0)
