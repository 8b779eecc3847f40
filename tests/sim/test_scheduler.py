"""The order of a tick (docs/architecture.md) logged and asserted on a scripted plant."""

from types import SimpleNamespace

import numpy as np
import pytest

from adrcarm.errors import ConfigError, SimulationDiverged
from adrcarm.sim import SimOptions, Task, simulate
from adrcarm.traj import JointReference


class ScriptedPlant:
    """A plant of the simulator's protocol whose encoder reads the number of integration steps
    taken so far; its kernels are Python functions that log (the Python engine runs them)."""

    SIGNALS = ("q", "qd", "q_motor", "qd_motor", "y_motor", "i_cmd", "i", "tau_load")

    def __init__(self, log, n=2):
        self.n = n
        self.log = log
        self.speed_limit = np.full(n, 1.0)
        self.blow_up_at = None
        self.model = SimpleNamespace(n=n)
        self.kernels = SimpleNamespace(measure=self._measure, peek=self._peek, step=self._step,
                                       record=self._record, check=self._check)

    def reset(self, q0):
        self.state = SimpleNamespace(q=np.array(q0, float), qd=np.zeros(self.n), steps=0)

    def draw_noise(self, N):
        return np.zeros((N, self.n)), np.zeros((N, self.n))

    def load_table(self, times):
        return np.zeros((len(times), self.n))

    def _peek(self, model, state, y):
        y[:] = state.steps

    def _measure(self, model, state, noise, y):
        self.log.append(("sample", state.steps))
        y[:] = state.steps

    def _step(self, model, state, i_cmd, load, cur_noise, dt):
        self.log.append(("integrate", state.steps, float(i_cmd[0])))
        state.steps += 1
        if self.blow_up_at is not None and state.steps >= self.blow_up_at:
            state.qd = np.array([0.0, np.nan])

    def _record(self, model, state, y, i_cmd, load, out):
        out[:] = 0.0
        out[0], out[1], out[4], out[5] = state.q, state.qd, y, i_cmd

    def _check(self, model, state, q_ref, speed_limit, max_error):
        bad = ~np.isfinite(state.qd)
        return (1, int(np.argmax(bad))) if bad.any() else (0, -1)

    def resolved_config(self):
        return {}


class LoggingController:
    def __init__(self, log, n=2, slow=10):
        self.n = n
        self.log = log
        self.slow = slow
        self._u = np.zeros(n)

    def tasks(self):
        return [Task("position", self.slow * 2e-4, self._pos), Task("velocity", 2e-4, self._vel)]

    def reset(self, y0):
        self.log.append(("reset", float(y0[0])))

    def _pos(self, k, t, y):
        self.log.append(("position", k, float(y[0])))

    def _vel(self, k, t, y):
        self.log.append(("velocity", k, float(y[0])))
        self._u = np.full(self.n, float(k))

    @property
    def command(self):
        return self._u

    def probes(self):
        return {"u": self._u}


def run(n_ticks=25, slow=10):
    log = []
    plant, ctrl = ScriptedPlant(log), LoggingController(log, slow=slow)
    ref = JointReference.hold(np.zeros(2), (n_ticks - 1) * 2e-4, 2e-4)
    res = simulate(plant, ctrl, ref)
    return log, res


def test_tick_order_sample_update_hold_integrate():
    log, _ = run()
    assert log[0] == ("reset", 0.0)
    body = log[1:]
    # tick 0: sample, position (slow loop first), velocity, then the plant integrates
    assert body[:4] == [("sample", 0), ("position", 0, 0.0), ("velocity", 0, 0.0), ("integrate", 0, 0.0)]
    # tick 1: only the fast loop; it sees the sample taken after one step
    assert body[4:7] == [("sample", 1), ("velocity", 1, 1.0), ("integrate", 1, 1.0)]
    pos_ticks = [e[1] for e in log if e[0] == "position"]
    assert pos_ticks == [0, 10, 20]
    vel_ticks = [e[1] for e in log if e[0] == "velocity"]
    assert vel_ticks == list(range(25))


def test_tasks_in_one_tick_see_the_same_sample_and_command_is_held():
    log, res = run()
    for k in (0, 10, 20):
        pos = next(e for e in log if e[0] == "position" and e[1] == k)
        vel = next(e for e in log if e[0] == "velocity" and e[1] == k)
        assert pos[2] == vel[2] == float(k)
    # the command held over tick k is the one computed in tick k (no extra delay)
    for e in log:
        if e[0] == "integrate":
            assert e[2] == float(e[1])
    np.testing.assert_array_equal(res["ctrl.u"][:, 0], np.arange(25.0))
    np.testing.assert_array_equal(res["y_motor"][:, 0], np.arange(25.0))
    np.testing.assert_allclose(res.time, np.arange(25) * 2e-4)


def test_a_task_may_keep_the_sample_it_was_given():
    # a Python controller that stores the arrays it is handed (as JointPD keeps y as its
    # previous sample) must find each tick's sample there afterwards, not the last one
    log = []
    ctrl = LoggingController(log)
    kept = []
    ctrl.tasks = lambda: [Task("velocity", 2e-4, lambda k, t, y: kept.append(y))]
    ref = JointReference.hold(np.zeros(2), 24 * 2e-4, 2e-4)
    res = simulate(ScriptedPlant(log), ctrl, ref)
    np.testing.assert_array_equal(np.array(kept)[:, 0], np.arange(25.0))
    np.testing.assert_array_equal(res["y_motor"][:, 0], np.arange(25.0))


def test_joint_pd_damps_with_its_backward_difference_velocity():
    # JointPD's D term on the real plant: u = kp (r - y) - kd (y_k - y_{k-1}) / h; checked
    # against the recorded encoder and command (the D term lost, u would be kp (r - y) alone)
    import adrcarm
    from adrcarm.plant import Plant, PlantConfig
    from adrcarm.sim import JointPD

    robot = adrcarm.load_robot("jr605")
    eta = robot.drives.eta
    ref = JointReference.hold(robot.q_home, 0.05, 2e-4)
    ref.q[1:, 0] += 0.002
    g = robot.gravity(robot.q_home) / (eta * robot.drives.k_m)
    kp, kd = np.full(6, 20.0), np.full(6, 0.05)
    res = simulate(Plant(robot, PlantConfig(elastic=False)), JointPD(ref, eta, kp=kp, kd=kd, i_bias=g), ref,
                   engine="python")
    y, u = res["y_motor"], res["i_cmd"]
    v = np.diff(y, axis=0) / 2e-4
    assert np.abs(v[:, 0]).max() > 1.0                     # the joint moved: the D term matters
    expect = kp * (ref.q[1:len(y)] * eta - y[1:]) - kd * v + g
    np.testing.assert_allclose(u[1:], np.clip(expect, -robot.drives.i_peak, robot.drives.i_peak), rtol=0, atol=1e-9)


def test_period_not_multiple_of_tick_is_refused():
    log = []
    ctrl = LoggingController(log)
    ctrl.tasks = lambda: [Task("position", 3e-4, lambda k, t, y: None)]
    ref = JointReference.hold(np.zeros(2), 0.01, 2e-4)
    with pytest.raises(ConfigError, match=r"position.period.*whole multiple of the simulator tick"):
        simulate(ScriptedPlant(log), ctrl, ref)


def test_divergence_names_joint_and_time():
    log = []
    plant = ScriptedPlant(log)
    plant.blow_up_at = 7
    ref = JointReference.hold(np.zeros(2), 0.01, 2e-4)
    with pytest.raises(SimulationDiverged) as exc:
        simulate(plant, LoggingController(log), ref)
    assert exc.value.joint == 1
    assert exc.value.time == pytest.approx(7 * 2e-4)
    assert "joint 2" in str(exc.value)


def test_record_every_decimates():
    log = []
    ref = JointReference.hold(np.zeros(2), 24 * 2e-4, 2e-4)
    res = simulate(ScriptedPlant(log), LoggingController(log), ref, options=SimOptions(record_every=5))
    np.testing.assert_allclose(res.time, np.arange(0, 25, 5) * 2e-4)
    np.testing.assert_array_equal(res["y_motor"][:, 0], np.arange(0, 25, 5))


def test_an_unstable_loop_on_the_real_plant_stops_with_a_diagnosis():
    import adrcarm
    from adrcarm.plant import Plant, PlantConfig
    from adrcarm.sim import JointPD

    robot = adrcarm.load_robot("jr605")
    ref = JointReference.hold(robot.q_home, 2.0, 2e-4)
    ref.q[1:, 2] += 0.01  # a 0.01 rad step on joint 3 after the start
    kp = np.zeros(6)
    kp[2] = -5.0  # positive feedback on joint 3 [A per motor rad]
    g = robot.gravity(robot.q_home) / (robot.drives.eta * robot.drives.k_m)
    ctrl = JointPD(ref, robot.drives.eta, kp=kp, kd=0.0, i_bias=g)
    with pytest.raises(SimulationDiverged) as exc:
        simulate(Plant(robot, PlantConfig(elastic=False)), ctrl, ref)
    assert exc.value.joint == 2
    assert 0 < exc.value.time < 2.0
    assert "joint 3" in str(exc.value) and "lost the reference" in str(exc.value)


def test_the_simulator_reads_only_what_the_plant_declares():
    """The speed check scales plant.speed_limit (none declared: no speed check, the others stay)
    and the result names the arm by plant.describe(); nothing else of the plant is read."""
    import adrcarm
    from adrcarm.plant import Plant, PlantConfig
    from adrcarm.sim.simulator import _Run

    log = []
    plant = ScriptedPlant(log)
    ref = JointReference.hold(np.zeros(2), 0.002, 2e-4)
    run = _Run(plant, LoggingController(log), ref, None, SimOptions(max_speed_factor=3.0))
    np.testing.assert_array_equal(run.speed_limit, [3.0, 3.0])
    del plant.speed_limit
    run = _Run(plant, LoggingController(log), ref, None, SimOptions())
    assert np.isinf(run.speed_limit).all()
    robot = adrcarm.load_robot("jr605")
    real = Plant(robot, PlantConfig(elastic=False))
    np.testing.assert_array_equal(real.speed_limit, robot.qd_max)
    ref6 = JointReference.hold(robot.q_home, 0.002, 2e-4)
    from adrcarm.sim import JointPD
    res = simulate(real, JointPD(ref6, robot.drives.eta, kp=0.0, kd=0.0), ref6)
    assert res.config["robot"] == {"name": "jr605", "source": str(robot.source), "eta": robot.drives.eta.tolist()}
