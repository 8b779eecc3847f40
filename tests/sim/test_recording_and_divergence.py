"""What the simulator records and when it stops, on both engines: the recorded reference is the
row of the tick it is recorded at, the motor-side signals are eta times the joint side, and a
lost reference stops the run at the first state compared with it."""

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from adrcarm.control import CascadeADRC, load_controller_config
from adrcarm.errors import SimulationDiverged
from adrcarm.sim import SimOptions, simulate
from adrcarm.traj import JointReference

sys.path.insert(0, str(Path(__file__).parents[1] / "control"))
from plants import FakeRobot, MotorPlant  # noqa: E402

DT = 2e-4


def _ref(N, jump_at=None):
    t = np.arange(N) * DT
    q = (0.01 * np.sin(7 * t))[:, None]
    if jump_at is not None:
        q[jump_at:] += 2.0
    return JointReference(t=t, q=q, qd=(0.07 * np.cos(7 * t))[:, None], qdd=np.zeros((N, 1)))


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_recorded_reference_is_the_row_of_the_same_tick(engine):
    ref = _ref(300)
    c = load_controller_config(None, "adrc", n=1)
    res = simulate(MotorPlant(1), CascadeADRC(c, FakeRobot(1), ref, DT), ref,
                   options=SimOptions(record_every=3), engine=engine)
    k = np.arange(0, 300, 3)
    np.testing.assert_array_equal(res.time, k * DT)
    np.testing.assert_array_equal(res["q_ref"], ref.q[k])
    np.testing.assert_array_equal(res["qd_ref"], ref.qd[k])


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_divergence_is_judged_against_the_reference_of_the_new_state(engine):
    """The reference jumps 2 rad at tick 50: the state at t_50 (after the step from tick 49) is
    the first one compared with it, so the run stops at exactly t = 50 dt."""
    ref = _ref(200, jump_at=50)
    c = dataclasses.replace(load_controller_config(None, "adrc", n=1), feedforward="off")
    with pytest.raises(SimulationDiverged) as exc:
        simulate(MotorPlant(1), CascadeADRC(c, FakeRobot(1), ref, DT), ref, engine=engine)
    assert exc.value.joint == 0
    assert exc.value.time == pytest.approx(50 * DT, abs=1e-12)
    assert "lost the reference" in str(exc.value)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_motor_side_signals_are_eta_times_the_joint_side_on_the_real_plant(engine):
    import adrcarm
    from adrcarm.control import CascadeADRC, load_controller_config
    from adrcarm.plant import Plant, PlantConfig

    robot = adrcarm.load_robot("jr605")
    ref = JointReference.hold(robot.q_home, 0.02, DT)
    ref.q[:, 0] += 0.001 * np.arange(len(ref))[:, None][:, 0] * DT   # a slow move of joint 1
    ctrl = CascadeADRC(load_controller_config(None, "adrc"), robot, ref)
    res = simulate(Plant(robot, PlantConfig(elastic=False)), ctrl, ref, engine=engine)
    eta = robot.drives.eta
    np.testing.assert_allclose(res["q_motor"], eta * res["q"], rtol=1e-15, atol=0)
    np.testing.assert_allclose(res["qd_motor"], eta * res["qd"], rtol=1e-15, atol=0)
    assert np.abs(res["q_motor"] - res["q"]).max() > 1.0        # eta is not 1
