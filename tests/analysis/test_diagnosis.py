"""adrcarm.analysis.diagnosis: runs that really diverge are explained by the rule they break.

Each run is built with gains that the configuration check would refuse, put in with
``dataclasses.replace`` (the check sits in ``load_controller_config``), simulated until
``SimulationDiverged``, and simulated again up to the tick before, so that ``likely_cause`` sees
the signals the simulator had recorded when it stopped.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from adrcarm import load_robot
from adrcarm.control import CascadeADRC, load_controller_config
from adrcarm.analysis.diagnosis import diagnose, likely_cause, loop_findings, velocity_loop_radius
from adrcarm.errors import SimulationDiverged
from adrcarm.plant import Plant, PlantConfig
from adrcarm.sim import simulate
from adrcarm.traj import JointReference

TICK = 2e-4


@pytest.fixture(scope="module")
def robot():
    return load_robot("jr605")


@pytest.fixture(scope="module")
def adrc():
    return load_controller_config(None, "adrc")


def _diverge(robot, cfg, duration):
    ref = JointReference.hold(robot.q_home, duration, TICK)
    plant = Plant(robot, PlantConfig())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # the observer overflows on purpose
        with pytest.raises(SimulationDiverged) as info:
            simulate(plant, CascadeADRC(cfg, robot, ref), ref)
        err = info.value
        res = simulate(Plant(robot, PlantConfig()), CascadeADRC(cfg, robot, ref), ref,
                       duration=err.time - TICK)
    return err, plant.resolved_config(), res.signals


def test_unstable_eso2_is_named(robot, adrc):
    # h2 beta03 = 4: the Euler ESO2 is unstable (its Jury test needs k1 - k2 < 2)
    cfg = dataclasses.replace(adrc, beta03=np.full(6, 2.0e4))
    err, pc, sig = _diverge(robot, cfg, 0.4)
    cause = likely_cause(cfg, robot, pc, err.joint, sig)
    assert cause is not None
    assert cause.startswith(f"joint {err.joint + 1}: likely cause: ESO2 is beyond its Euler limit")
    assert "h2 beta03 = 4" in cause and "lower adrc.beta03" in cause


def test_unstable_eso1_is_named_and_shown_first_in_signals(robot, adrc):
    cfg = dataclasses.replace(adrc, beta01=np.full(6, 2000.0))     # h1 beta01 = 4
    err, pc, sig = _diverge(robot, cfg, 1.0)
    cause = likely_cause(cfg, robot, pc, err.joint, sig)
    assert "likely cause: ESO1 is beyond its Euler limit" in cause
    assert "ctrl.z11 was the first controller signal" in cause or \
        "ctrl.z12 was the first controller signal" in cause


def test_current_limit_is_named(robot, adrc):
    # a current limit of 0.1 % of i_peak cannot hold joint 3 against gravity: it falls
    cfg = dataclasses.replace(adrc, current_limit_scale=0.001)
    err, pc, sig = _diverge(robot, cfg, 1.0)
    cause = likely_cause(cfg, robot, pc, err.joint, sig)
    lim = 0.001 * robot.drives.i_peak[err.joint]
    assert f"saturated at -{lim:.4g} A" in cause or f"saturated at +{lim:.4g} A" in cause
    assert "the feedforward alone asks" in cause   # gravity needs more than the limit
    # and the current was at the limit for the whole run (it never could hold the arm)
    n = sig["i_cmd"].shape[0]
    assert f"for the last {n} ticks" in cause


def test_default_gains_have_no_cause(robot, adrc):
    for j in range(6):
        assert loop_findings(adrc, robot, None, j) == []
    assert likely_cause(adrc, robot, None, 2, {}) is None


def test_velocity_loop_radius_by_hand():
    b, h = 1000.0, TICK
    # ideal current loop, no delay: v+ = (1 - h b K) v
    assert velocity_loop_radius(b, 1.0, None, h) == pytest.approx(abs(1 - h * b * 1.0), rel=1e-12)
    assert velocity_loop_radius(b, 11.0, None, h) == pytest.approx(1.2, rel=1e-12)
    # one tick of delay: z^2 - z + h b K = 0; complex roots of modulus sqrt(h b K)
    assert velocity_loop_radius(b, 1.5, None, h, delay=1) == pytest.approx(math.sqrt(0.3), rel=1e-9)
    # a current loop of bandwidth w adds the pole exp(-w h) (K = 0 leaves the open loop)
    assert velocity_loop_radius(b, 0.0, 500.0, h) == pytest.approx(1.0)


def test_the_diagnosis_b0_is_the_controllers_eq13(robot, adrc):
    """The b0 behind b/b0 is zeta k_m / J (Eq. 13) of the nominal robot, for either J."""
    from adrcarm.analysis.diagnosis import _true_gain

    d = robot.drives
    M = robot.mass_matrix(np.asarray(robot.q_home, float))
    for j in range(robot.n):
        _, b0 = _true_gain(robot, None, adrc, j, robot.q_home)
        assert b0 == pytest.approx(adrc.zeta[j] * d.k_m[j] / d.J_m[j], rel=1e-15)
        link = dataclasses.replace(adrc, b0_inertia="rotor+link")
        _, b0 = _true_gain(robot, None, link, j, robot.q_home)
        assert b0 == pytest.approx(adrc.zeta[j] * d.k_m[j] * d.eta[j] ** 2 / M[j, j], rel=1e-13)


def test_delays_in_the_velocity_loop_are_named(robot, adrc):
    # four ticks of sensor + command delay put the velocity loop with ESO2 outside the unit
    # circle (the Table 2 gains leave it at |z| = 0.84-0.93 without delay)
    pc = {"current_loop": True, "current_bandwidth": [6283.2] * 6, "delay_ticks": 2,
          "command_delay_ticks": 2, "elastic": True}
    found = loop_findings(adrc, robot, pc, 0)
    assert found and "velocity loop with ESO2 through the current loop (6283 rad/s) and 4 " \
        "tick(s) of delay" in found[0][1]
    assert not loop_findings(adrc, robot, dict(pc, delay_ticks=0, command_delay_ticks=0), 0)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_the_simulators_divergence_message_names_the_cause(robot, adrc, engine):
    # the same run as test_unstable_eso2_is_named: simulate() appends the diagnosis it is given
    cfg = dataclasses.replace(adrc, beta03=np.full(6, 2.0e4))
    ref = JointReference.hold(robot.q_home, 0.4, TICK)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(SimulationDiverged) as info:
            simulate(Plant(robot, PlantConfig()), CascadeADRC(cfg, robot, ref), ref, engine=engine,
                     diagnose=diagnose)
    msg = str(info.value)
    assert "likely cause: ESO2 is beyond its Euler limit" in msg and "h2 beta03 = 4" in msg, msg
