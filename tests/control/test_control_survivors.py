"""Controller behaviour a mutation check of the earlier tests let through, checked through
``simulate()`` against what the equations say (written here, independently of the library)."""

import dataclasses
import math

import numpy as np
import pytest

from adrcarm.control import CascadeADRC, CascadePI, load_controller_config
from adrcarm.traj.reference import JointReference

from plants import FakeRobot, MotorPlant, run

DT = 2e-4
ETA = 100.0


def ramp(N, c=0.1, t0=0.05):
    t = np.arange(N) * DT
    q = np.where(t > t0, c * (t - t0), 0.0)[:, None]
    qd = np.where(t > t0, c, 0.0)[:, None]
    return JointReference(t=t, q=q, qd=qd, qdd=np.zeros_like(q))


def fal_here(e, a, d):
    """Eq. 16 by its two branches."""
    return abs(e) ** a * math.copysign(1.0, e) if abs(e) > d else e / d ** (1.0 - a)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_eso2_runs_eq20_with_its_own_alpha_and_delta(engine):
    """ESO2 (velocity loop, Eq. 20) replayed here from the recorded signals with ESO2's own
    beta03, beta04, eso2_alpha, eso2_delta = h2 (not ESO1's delta = h1)."""
    N = 1500
    ref = ramp(N)
    c = load_controller_config(None, "adrc", n=1)
    # ESO2 given an exponent of its own (the defaults share 0.5 with ESO1, which would let ESO1's
    # alpha pass for ESO2's)
    c = dataclasses.replace(c, feedback_velocity="difference", eso2_alpha=np.array([0.7]))
    assert c.eso2_delta[0] != c.eso1_delta[0] and c.eso2_alpha[0] != c.eso1_alpha[0]
    load = lambda t: np.array([0.2 if t > 0.15 else 0.0])
    # the recorded encoder samples give the ESO2 input x2 = (y_k - y_{k-1}) / h2
    Q, V, U, P = run(CascadeADRC(c, FakeRobot(1, eta=ETA), ref, DT), MotorPlant(1, wc=6283.0), N,
                     DT, load, engine=engine)
    y = Q[:, 0]                                    # exact encoder (quantum 0): y = q_motor
    x2 = np.r_[0.0, np.diff(y) / DT]
    b0 = c.zeta[0] * 0.354 / 1.3e-4
    h = c.h2
    z1, z2 = P["z21"][:, 0], P["z22"][:, 0]
    u_in = b0 * (P["u"][:, 0] - P["u_ff"][:, 0]) + ETA * ref.qdd[:, 0]
    worst = 0.0
    for k in range(1, N - 1):
        e = z1[k] - x2[k]
        z1n = z1[k] + h * (z2[k] + u_in[k] - c.beta03[0] * fal_here(e, 1.0, 1.0))
        z2n = z2[k] - h * c.beta04[0] * fal_here(e, c.eso2_alpha[0], c.eso2_delta[0])
        worst = max(worst, abs(z2n - z2[k + 1]) / (1.0 + abs(z2n)))
        assert abs(z1n - z1[k + 1]) < 1e-9 * (1.0 + abs(z1n))
    assert worst < 1e-9


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_low_pass_on_the_current_has_its_pole_at_exp_minus_2_pi_f_h(engine):
    """PI (no feedforward, no saturation): u_k = u_{k-1} + c (u_acc_k / b0 - u_{k-1}) with
    c = 1 - exp(-2 pi f h2), read back from the recorded command and acceleration."""
    f = 300.0
    c = dataclasses.replace(load_controller_config(None, "pi", n=1), u_filter_hz=np.array([f]))
    N = 1200
    ctrl = CascadePI(c, FakeRobot(1, eta=ETA, i_peak=1e6), ramp(N), DT)
    _, _, U, P = run(ctrl, MotorPlant(1), N, DT, engine=engine)
    b0 = c.zeta[0] * 0.354 / 1.3e-4
    u, x = U[:, 0], P["u_acc"][:, 0] / b0
    k = np.arange(400, N)
    num, den = u[k] - u[k - 1], x[k] - u[k - 1]
    big = np.abs(den) > 1e-3 * np.abs(den).max()
    gain = num[big] / den[big]
    np.testing.assert_allclose(gain, 1.0 - math.exp(-2 * math.pi * f * c.h2), rtol=1e-6)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_td_position_feedback_is_the_sample_of_the_same_tick(engine):
    """feedback_position = "td": x1 + h0 x2 of Eq. 18 is the sample of t_k in the TD's linear
    zone (x1 alone is the previous sample, one tick late)."""
    c = dataclasses.replace(load_controller_config(None, "pi", n=1), feedback_position="td")
    N = 1500
    ref = ramp(N, c=0.2)
    Q, _, _, P = run(CascadePI(c, FakeRobot(1, eta=ETA), ref, DT), MotorPlant(1), N, DT, engine=engine)
    k = np.arange(0, N, 10)                        # position-task ticks (h1 = 10 ticks)
    moving = np.abs(np.diff(Q[:, 0]))[k[1:] - 1].max()
    assert moving > 1e-3                           # one tick of motion is far above the tolerance
    np.testing.assert_allclose(P["x1"][k, 0], Q[k, 0], rtol=0, atol=1e-9)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_arranged_reference_is_read_at_the_same_instant(engine):
    """td_reference: on a ramp inside the command TD's linear zone, q_m = r1 + h0 r2 equals the
    reference of tick k (r1 alone lags one tick, speed x h0)."""
    c = dataclasses.replace(load_controller_config(None, "adrc", n=1), td_reference=True)
    N = 1000
    ref = ramp(N, c=0.2)
    _, _, _, P = run(CascadeADRC(c, FakeRobot(1, eta=ETA), ref, DT), MotorPlant(1), N, DT, engine=engine)
    speed_h = ETA * 0.2 * DT                       # one tick of the motor reference: 4e-3 rad
    np.testing.assert_allclose(P["q_m"][:, 0], ETA * ref.q[:, 0], rtol=0, atol=1e-6 * speed_h)
