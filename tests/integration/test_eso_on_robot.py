"""On the six-joint robot, each channel's ESO2 follows the true lumped disturbance (Eq. 12, 20).

The truth is computed from the plant's own state, not from the controller: on a rigid plant with
an ideal current loop the motor acceleration is ``eta q''`` and the control acting beyond the
feedforward is ``b0 (i - u_ff)``; the rotor-inertia part of ``u_ff`` accelerates the rotor by
``eta q''_ref``, which the observer is told (``eso_reference_acceleration``). So the lumped unknown
disturbance of channel j is ``f_j = eta_j (q''_j - q''_ref,j) - b0_j (i_j - u_ff_j)``, what ``z22``
is built to estimate. The model misses
20 % of the masses and inertias and load steps (10, 15, 8, 0, 0, 0.3 N m) hit the joints mid-path, so ``f`` is large.
"""

import dataclasses

import numpy as np
import pytest

import adrcarm
from adrcarm.control import CascadeADRC, load_controller_config
from adrcarm.plant import Plant, PlantConfig, SensorConfig, loads
from adrcarm.sim import simulate
from adrcarm.traj import joint_reference, paper_circle


@pytest.fixture(scope="module")
def setting():
    robot = adrcarm.load_robot("jr605")
    ref = joint_reference(robot, paper_circle(8.0, cycles=1, dwell=0.1))
    return robot, ref, robot.with_changes(mass_scale=0.8, inertia_scale=0.8)


# Tolerances (RMS error over the range of f, both averaged over 2 ms = 10 samples so that the
# comparison is on the observer's own time scale: its slowest linear-zone pole is ~840 rad/s).
# The linear ESO (poles at omega_o) tracks to about 2 %. The Table 2 nonlinear ESO uses fal with
# delta = h2 = 2e-4 (Eq. 20): its slope near zero is 25x its slope at |e| = 0.3 rad/s, so it both
# lags large disturbances and chatters on small ones; measured 12-19 %, bound 20 %.
@pytest.mark.parametrize("eso, bound", [("linear_exact", 0.05), ("nonlinear", 0.20)])
def test_eso2_follows_the_lumped_disturbance(setting, eso, bound):
    robot, ref, nominal = setting
    plant = Plant(robot, PlantConfig(elastic=False, current_loop=False, sensors=SensorConfig(quantize=False)),
                  tau_load=loads.step(0.5, [10.0, 15.0, 8.0, 0.0, 0.0, 0.3]))
    cfg = dataclasses.replace(load_controller_config(None, "adrc"), eso=eso)
    res = simulate(plant, CascadeADRC(cfg, nominal, ref), ref)
    b0 = cfg.zeta * nominal.drives.k_m / nominal.drives.J_m  # Eq. 13
    eta = robot.drives.eta
    qdd = np.gradient(res["qd"], res.time[1] - res.time[0], axis=0)
    assert cfg.eso_reference_acceleration and cfg.feedforward == "full"
    qdd_ref = ref.qdd[: len(res.time)]
    f_true = eta * (qdd - qdd_ref) - b0 * (res["i"] - res["ctrl.u_ff"])
    k = np.ones(10) / 10
    smooth = lambda x: np.array([np.convolve(x[:, j], k, mode="valid") for j in range(6)]).T
    ft, zt = smooth(f_true)[300:], smooth(res["ctrl.z22"])[300:]  # after the observer's start-up
    for j in (0, 1, 2, 5):  # the joints that move (joint 4 does not, joint 5 barely)
        span = np.ptp(ft[:, j])
        err = np.sqrt(np.mean((zt[:, j] - ft[:, j]) ** 2))
        assert span > 500.0, (j, span)          # a disturbance worth observing [motor rad/s^2]
        assert err < bound * span, (j, err / span)
