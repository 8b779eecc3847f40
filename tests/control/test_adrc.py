"""Cascade and second-order ADRC on a one-joint reference motor plant written in tests/control/plants.py."""

import dataclasses
import math

import numpy as np
import pytest

from adrcarm.control import CascadeADRC, SecondOrderADRC, load_controller_config
from adrcarm.sim.controller import Controller
from adrcarm.traj.reference import JointReference

from plants import FakeRobot, MotorPlant, run

DT = 2e-4
ETA = 100.0


def ramp_reference(N, c=0.1, t0=0.2):
    t = np.arange(N) * DT
    q = np.where(t > t0, c * (t - t0), 0.0)[:, None]
    qd = np.where(t > t0, c, 0.0)[:, None]
    return JointReference(t=t, q=q, qd=qd, qdd=np.zeros_like(q))


def cfg(kind="adrc", **kw):
    """Defaults with changes, validated by the same rules as a file."""
    from adrcarm.control.rules import check_stability

    c = dataclasses.replace(load_controller_config(None, kind, n=1), **kw)
    check_stability(c, "<test>", kind)
    return c


def test_protocol_tasks_probes():
    ref = ramp_reference(100)
    c = CascadeADRC(cfg(), FakeRobot(1, eta=ETA), ref, DT)
    assert isinstance(c, Controller)
    names = [t.name for t in c.tasks()]
    assert names == ["position", "velocity"]
    assert [t.period for t in c.tasks()] == [pytest.approx(2e-3), pytest.approx(2e-4)]
    c.reset(np.zeros(1))
    p = c.probes()
    for k in ("z11", "z12", "z21", "z22", "u1", "u_ff", "u"):
        assert p[k].shape == (1,)
    assert c.command.shape == (1,)


@pytest.mark.parametrize("eso", ["nonlinear", "linear_euler", "linear_exact"])
@pytest.mark.parametrize("J_ratio", [1.0, 2.4])      # true inertia vs the nominal rotor inertia
def test_rejects_step_load_and_tracks_ramp(eso, J_ratio):
    N = 9000
    ref = ramp_reference(N)
    rob = FakeRobot(1, eta=ETA)
    ctrl = CascadeADRC(cfg(eso=eso), rob, ref, DT)
    plant = MotorPlant(1, J=1.3e-4 * J_ratio, k_m=0.354, wc=6283.0)
    load = lambda t: np.array([0.3 if t > 1.0 else 0.0])      # N m at the motor: 0.85 A worth
    Q, V, U, P = run(ctrl, plant, N, DT, load)
    e = ETA * ref.q[:, 0] - Q[:, 0]
    assert abs(e[4990]) < 1e-6                     # ramp tracked with zero steady error
    assert np.abs(e[5000:]).max() < 1e-2           # the load step is a small bump ...
    assert np.abs(e[8000:]).max() < 1e-6           # ... and rejected completely
    assert U[-1, 0] == pytest.approx(0.3 / 0.354, rel=1e-3)
    # z22 estimates F2 = -b0 * (load current) in the observer's units: -b0 * 0.3/0.354
    b0 = 0.95 * 0.354 / 1.3e-4
    assert P["z22"][-1, 0] == pytest.approx(-b0 * 0.3 / 0.354, rel=1e-3)


def test_eso_timing_aligned_vs_paper():
    """Eq. 19 literal order compares the estimate for t_{k+1} with the reference at t_k: a ramp
    error of speed x h1. The aligned order has none."""
    N = 8000
    ref = ramp_reference(N)
    c_motor = ETA * 0.1
    out = {}
    for timing in ("aligned", "paper"):
        ctrl = CascadeADRC(cfg(eso_timing=timing), FakeRobot(1, eta=ETA), ref, DT)
        Q, *_ = run(ctrl, MotorPlant(1), N, DT)
        out[timing] = (ETA * ref.q[:, 0] - Q[:, 0])[-3000:].mean()
    assert abs(out["aligned"]) < 1e-9
    assert out["paper"] == pytest.approx(c_motor * 2e-3, rel=0.05)


def test_velocity_feedforward_removes_ramp_lag():
    """Without eta qd_ref in u1 the P position loop lags a ramp by speed / beta1 (z12 only sees
    the mismatch between commanded and actual speed, which the velocity loop keeps at zero)."""
    N = 6000
    ref = ramp_reference(N)
    c_motor = ETA * 0.1
    errs = {}
    for vff in ("off", "velocity"):
        ctrl = CascadeADRC(cfg(velocity_feedforward=vff, eso="linear_exact"), FakeRobot(1, eta=ETA),
                           ref, DT)
        Q, *_ = run(ctrl, MotorPlant(1), N, DT)
        errs[vff] = (ETA * ref.q[:, 0] - Q[:, 0])[-1]
    assert errs["off"] == pytest.approx(c_motor / 400.0, rel=1e-3)
    assert abs(errs["velocity"]) < 1e-9


def test_feedforward_uses_nominal_model_only():
    """Gravity known to the nominal model is compensated by u_ff, not by the observer."""
    N = 3000
    ref = JointReference.hold(np.zeros(1), (N - 1) * DT, DT)
    g = 5.0                                          # joint N m = 0.05 N m at the motor
    nominal = FakeRobot(1, eta=ETA, g=g)
    ctrl = CascadeADRC(cfg(), nominal, ref, DT)
    load = lambda t: np.array([g / ETA])
    Q, V, U, P = run(ctrl, MotorPlant(1), N, DT, load)
    np.testing.assert_allclose(P["u_ff"][:, 0], g / (ETA * 0.354))
    assert np.abs(P["z22"][:, 0]).max() < 1e-6 and np.abs(Q).max() < 1e-9
    # a model error (nominal says 0) is taken by z22 instead
    ctrl = CascadeADRC(cfg(), FakeRobot(1, eta=ETA), ref, DT)
    Q, V, U, P = run(ctrl, MotorPlant(1), N, DT, load)
    b0 = 0.95 * 0.354 / 1.3e-4                       # zeta k_m / J_m: z22 = -b0 * (load current)
    assert P["z22"][-1, 0] == pytest.approx(-b0 * (g / ETA) / 0.354, rel=1e-3)
    assert U[-1, 0] == pytest.approx(g / (ETA * 0.354), rel=1e-3)


@pytest.mark.parametrize("eso", ["nonlinear", "linear_exact"])
def test_limits_hold_and_observers_do_not_wind_up(eso):
    """A load beyond k_m i_peak for 50 ms: the command sits at i_peak; z22 sees the limited u
    (so it estimates the true disturbance); z12 is held while the current is limited (else it
    integrates the speed the current cannot deliver). The joint recovers with little overshoot."""
    N = 6000
    ref = JointReference.hold(np.zeros(1), (N - 1) * DT, DT)
    rob = FakeRobot(1, eta=ETA, i_peak=20.0)
    tau = 9.0                                        # > k_m i_peak = 7.08 N m
    load = lambda t: np.array([tau if 0.2 < t < 0.25 else 0.0])
    res = {}
    for freeze in (True, False):
        ctrl = CascadeADRC(cfg(eso=eso, eso1_freeze_on_saturation=freeze), rob, ref, DT)
        res[freeze] = run(ctrl, MotorPlant(1), N, DT, load)
    Q, V, U, P = res[True]
    k_off = int(0.25 / DT)
    assert np.abs(U).max() <= 20.0 + 1e-12
    assert np.all(U[int(0.21 / DT):k_off, 0] == pytest.approx(20.0))
    b0 = 0.95 * 0.354 / 1.3e-4
    # z22 never exceeds the true disturbance -b0 tau / k_m (fed the limited current, no windup)
    assert np.abs(P["z22"]).max() <= 1.1 * b0 * tau / 0.354
    assert np.abs(P["z12"]).max() < 100.0
    peak = np.abs(Q[:k_off + 1, 0]).max()
    assert np.abs(Q[-500:, 0]).max() < 1e-6
    assert Q[k_off:, 0].max() < 0.2 * peak
    # the same run without the hold: z12 winds up, the overshoot grows
    Q2, V2, U2, P2 = res[False]
    assert np.abs(P2["z12"]).max() > 4 * np.abs(P["z12"]).max()
    assert Q2[k_off:, 0].max() > 1.5 * Q[k_off:, 0].max()


def test_velocity_command_limit():
    N = 2000
    t = np.arange(N) * DT
    q = np.where(t > 0.01, 1.0, 0.0)[:, None]        # a 1 rad joint step: 100 motor rad
    ref = JointReference(t=t, q=q, qd=np.zeros_like(q), qdd=np.zeros_like(q))
    c = cfg(velocity_limit_scale=0.2, feedforward="off")  # 0.2 * 100 * 5 = 100 motor rad/s
    ctrl = CascadeADRC(c, FakeRobot(1, eta=ETA), ref, DT)
    Q, V, U, P = run(ctrl, MotorPlant(1), N, DT)
    assert np.abs(P["u1"]).max() == pytest.approx(100.0)
    assert np.abs(V).max() < 110.0
    assert np.abs(P["z12"]).max() < 100.0            # ESO1 saw the limited u1: no windup


def test_low_pass_filters_stay_within_limits():
    N = 3000
    ref = ramp_reference(N, c=0.5)
    ctrl = CascadeADRC(cfg(u_filter_hz=np.array([800.0]), u1_filter_hz=np.array([200.0]),
                           eso="linear_exact"), FakeRobot(1, eta=ETA, i_peak=2.0), ref, DT)
    Q, V, U, P = run(ctrl, MotorPlant(1), N, DT)
    assert np.abs(U).max() <= 2.0 + 1e-12
    e = ETA * ref.q[:, 0] - Q[:, 0]
    assert abs(e[-1]) < 1e-3


@pytest.mark.parametrize("eso", ["nonlinear", "linear_exact", "linear_euler"])
def test_second_order_adrc(eso):
    N = 9000
    ref = ramp_reference(N)
    ctrl = SecondOrderADRC(cfg("adrc2", eso=eso), FakeRobot(1, eta=ETA), ref, DT)
    assert [t.name for t in ctrl.tasks()] == ["position"]
    load = lambda t: np.array([0.3 if t > 1.0 else 0.0])
    Q, V, U, P = run(ctrl, MotorPlant(1, wc=6283.0), N, DT, load)
    e = ETA * ref.q[:, 0] - Q[:, 0]
    assert abs(e[4990]) < 1e-5
    assert np.abs(e[8000:]).max() < 1e-5
    assert np.abs(e[5000:]).max() < 5e-2


def test_six_joints_vectorised_match_single_joint():
    """Joint j of a 6-joint controller behaves exactly as a 1-joint controller with joint j's gains."""
    N = 1500
    ref1 = ramp_reference(N)
    ref6 = JointReference(t=ref1.t, q=np.tile(ref1.q, 6), qd=np.tile(ref1.qd, 6),
                          qdd=np.tile(ref1.qdd, 6))
    c6 = load_controller_config(None, "adrc", n=6)
    ctrl6 = CascadeADRC(c6, FakeRobot(6, eta=ETA), ref6, DT)
    Q6, *_ = run(ctrl6, MotorPlant(6), N, DT)
    for j in (0, 5):
        c1 = dataclasses.replace(load_controller_config(None, "adrc", n=1),
                                 **{f.name: getattr(c6, f.name)[j:j + 1]
                                    for f in dataclasses.fields(c6)
                                    if isinstance(getattr(c6, f.name), np.ndarray)})
        Q1, *_ = run(CascadeADRC(c1, FakeRobot(1, eta=ETA), ref1, DT), MotorPlant(1), N, DT)
        np.testing.assert_allclose(Q6[:, j], Q1[:, 0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("add_acc", [True, False])
def test_eso2_input_includes_reference_acceleration(add_acc):
    """u_ff from inverse_dynamics contains the rotor inertia term, which accelerates the rotor
    along the reference. With an exact model, the consistent ESO2 input b0 (u - u_ff) + eta qdd_ref
    leaves z22 = 0; without the term z22 has to estimate the reference acceleration."""
    N = 6000
    t = np.arange(N) * DT
    a = 1.0     # joint rad/s^2 -> 100 motor rad/s^2; speed stays < r h0 (TD in its linear zone)
    q = (0.5 * a * t**2)[:, None]
    ref = JointReference(t=t, q=q, qd=(a * t)[:, None], qdd=np.full((N, 1), a))
    rob = FakeRobot(1, eta=ETA)
    ctrl = CascadeADRC(cfg(eso="linear_exact", eso_reference_acceleration=add_acc, zeta=np.ones(1)),
                       rob, ref, DT)
    Q, V, U, P = run(ctrl, MotorPlant(1), N, DT)
    z22 = P["z22"][-1000:, 0]
    if add_acc:
        assert np.abs(z22).max() < 1e-6 * ETA * a
        assert abs(ETA * q[-1, 0] - Q[-1, 0]) < 1e-7
    else:
        assert z22.mean() == pytest.approx(ETA * a, rel=0.01)


def test_td_arranges_the_transition_of_a_step_command():
    """td_reference: a 0.5 joint rad step (50 motor rad) becomes a time-optimal transition of
    acceleration r; the motor follows it without saturating the velocity command."""
    N = 6000
    t = np.arange(N) * DT
    q = np.where(t > 0.01, 0.5, 0.0)[:, None]
    ref = JointReference(t=t, q=q, qd=np.zeros_like(q), qdd=np.zeros_like(q))
    r = 2000.0                                        # motor rad/s^2
    c = cfg(td_reference=True, td_reference_r=np.array([r]), feedforward="off")
    ctrl = CascadeADRC(c, FakeRobot(1, eta=ETA), ref, DT)
    Q, V, U, P = run(ctrl, MotorPlant(1), N, DT)
    T = 2 * np.sqrt(50.0 / r)                          # 0.316 s
    assert np.abs(P["u1"]).max() < 1.05 * np.sqrt(50.0 * r)   # peak speed of the arranged move
    assert np.abs(P["u1"]).max() < ctrl.v_max[0]
    k_T = int((0.01 + T) / DT)
    assert abs(Q[k_T + 500, 0] - 50.0) < 1e-3
    assert Q[:, 0].max() < 50.0 * 1.001                # no overshoot
    assert abs(Q[int((0.01 + T / 2) / DT), 0] - 25.0) < 1.0


def test_ramp_tracking_does_not_depend_on_the_simulator_tick():
    """At a 100 us tick (h1, h2 unchanged) the reference table has two rows per h2: the ESO1 speed
    window must still span h1, or z12 absorbs half the speed (a lag of speed / (2 beta1))."""
    dt = 1e-4
    N = 12000
    t = np.arange(N) * dt
    q = np.where(t > 0.2, 0.1 * (t - 0.2), 0.0)[:, None]
    ref = JointReference(t=t, q=q, qd=np.where(t > 0.2, 0.1, 0.0)[:, None], qdd=np.zeros_like(q))
    c = load_controller_config(None, "adrc", tick=dt, n=1)
    c = dataclasses.replace(c, eso="linear_exact")
    ctrl = CascadeADRC(c, FakeRobot(1, eta=ETA), ref, dt)
    Q, _, _, P = run(ctrl, MotorPlant(1), N, dt)
    assert abs(ETA * ref.q[-1, 0] - Q[-1, 0]) < 1e-6       # no steady ramp lag (was 1.25e-2)
    assert abs(P["z12"][-1, 0]) < 1e-3                      # and no speed "disturbance" (was 5.0)


def fal_here(e, a, d):
    """Eq. 16 by its two branches."""
    return abs(e) ** a * math.copysign(1.0, e) if abs(e) > d else e / d ** (1.0 - a)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_eso2_runs_eq20_with_its_own_alpha_and_delta(engine):
    """ESO2 (velocity loop, Eq. 20) replayed here from the recorded signals with ESO2's own
    beta03, beta04, eso2_alpha, eso2_delta = h2 (not ESO1's delta = h1)."""
    N = 1500
    ref = ramp_reference(N, t0=0.05)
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
def test_arranged_reference_is_read_at_the_same_instant(engine):
    """td_reference: on a ramp inside the command TD's linear zone, q_m = r1 + h0 r2 equals the
    reference of tick k (r1 alone lags one tick, speed x h0)."""
    c = dataclasses.replace(load_controller_config(None, "adrc", n=1), td_reference=True)
    N = 1000
    ref = ramp_reference(N, c=0.2, t0=0.05)
    _, _, _, P = run(CascadeADRC(c, FakeRobot(1, eta=ETA), ref, DT), MotorPlant(1), N, DT, engine=engine)
    speed_h = ETA * 0.2 * DT                       # one tick of the motor reference: 4e-3 rad
    np.testing.assert_allclose(P["q_m"][:, 0], ETA * ref.q[:, 0], rtol=0, atol=1e-6 * speed_h)
