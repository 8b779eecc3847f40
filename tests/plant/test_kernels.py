"""The plant protocol: model/state records, the compiled kernels, noise and load tables."""

import numpy as np
import pytest

import adrcarm
from adrcarm.plant import Plant, PlantConfig, SensorConfig, kernels, loads


@pytest.fixture(scope="module")
def robot():
    return adrcarm.load_robot("jr605")


def test_draw_noise_rows_are_what_the_python_plant_adds_each_tick(robot):
    # Two identical plants: one driven through its Python methods (which draw noise per tick),
    # one through the kernels with the rows of draw_noise: the same samples and states.
    cfg = PlantConfig(sensors=SensorConfig(noise_std_motor=2e-4, delay_ticks=2, seed=3), current_noise_std=0.05,
                      command_delay_ticks=1)
    a, b = Plant(robot, cfg), Plant(robot, cfg)
    a.reset(robot.q_home)
    b.reset(robot.q_home)
    N = 40
    sensor, current = b.draw_noise(N)
    assert sensor.std() > 0 and current.std() > 0
    y_b = np.empty(6)
    rng = np.random.default_rng(0)
    for k in range(N):
        cmd = a.i + 0.2 * rng.standard_normal(6)
        y_a = a.measure()
        kernels.measure(b.model, b.state, sensor[k], y_b)
        np.testing.assert_array_equal(y_a, y_b)
        a.step(cmd, k * 2e-4, 2e-4)
        kernels.step(b.model, b.state, cmd, np.zeros(6), current[k], 2e-4)
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.i, b.i)
    # a reset starts the same noise again
    a.reset(robot.q_home)
    np.testing.assert_array_equal(a._rng.standard_normal(6) * a.noise_std, sensor[0])


def test_peek_is_the_quantised_motor_angle_and_leaves_the_delay_line(robot):
    plant = Plant(robot, PlantConfig(elastic=False, sensors=SensorConfig(delay_ticks=1)))
    plant.reset(robot.q_home)
    plant.theta = plant.theta + 1.3e-5  # between counts
    res = plant.encoder_resolution
    expected = np.round(plant.eta * plant.theta / res) * res
    buf = plant.state.y_buf.copy()
    np.testing.assert_array_equal(plant.peek(), expected)
    np.testing.assert_array_equal(plant.state.y_buf, buf)
    assert np.abs(expected - plant.eta * plant.theta).max() > 0  # quantisation did something


def test_record_writes_the_signals_in_their_declared_order(robot):
    plant = Plant(robot, PlantConfig(elastic=True))
    plant.reset(robot.q_home)
    plant.thetad = np.arange(6) * 0.01
    y, i_cmd, tl = np.full(6, 0.5), np.full(6, -0.25), np.arange(6.0)
    out = np.empty((len(plant.SIGNALS), 6))
    kernels.record(plant.model, plant.state, y, i_cmd, tl, out)
    expect = {"q": plant.q, "qd": plant.qd, "q_motor": plant.eta * plant.theta,
              "qd_motor": plant.eta * plant.thetad, "y_motor": y, "i_cmd": i_cmd, "i": plant.i, "tau_load": tl}
    assert set(plant.SIGNALS) == set(expect)
    for row, name in enumerate(plant.SIGNALS):
        np.testing.assert_array_equal(out[row], expect[name], err_msg=name)


def test_check_reports_the_first_bad_joint(robot):
    plant = Plant(robot, PlantConfig(elastic=False))
    plant.reset(robot.q_home)
    lim = np.full(6, 5.0)
    ref = plant.q.copy()
    m, s = plant.model, plant.state
    assert kernels.check(m, s, ref, lim, 0.1) == (kernels.OK, -1)
    s.q[4] += 0.2
    s.q[2] += 0.3
    assert kernels.check(m, s, ref, lim, 0.1) == (kernels.LOST, 2)  # the furthest beyond the bound
    s.qd[3] = -6.0
    assert kernels.check(m, s, ref, lim, 0.1) == (kernels.TOO_FAST, 3)
    s.theta[5] = np.nan
    assert kernels.check(m, s, ref, lim, 0.1) == (kernels.NONFINITE, 5)


def test_load_table_evaluates_the_load_once_per_tick(robot):
    plant = Plant(robot, PlantConfig(elastic=False), tau_load=loads.step(0.001, [1.0, 2, 3, 4, 5, 6]))
    t = np.arange(10) * 2e-4
    table = plant.load_table(t)
    np.testing.assert_array_equal(table[:5], 0.0)
    np.testing.assert_array_equal(table[5:], np.tile([1.0, 2, 3, 4, 5, 6], (5, 1)))
    np.testing.assert_array_equal(Plant(robot).load_table(t), 0.0)


def test_rigid_and_elastic_models_share_one_compiled_type(robot):
    from numba import typeof

    a = Plant(robot, PlantConfig(elastic=True))
    b = Plant(robot, PlantConfig(elastic=False, integrator="multirate", current_loop=False))
    a.reset(robot.q_home)
    b.reset(robot.q_home)
    assert typeof(a.model) == typeof(b.model)
    assert typeof(a.state) == typeof(b.state)


def test_multirate_automatic_substeps_halve_omega_h(robot):
    p = Plant(robot, PlantConfig(elastic=True, integrator="multirate"))
    p.reset(robot.q_home)
    p.step(p.i, 0.0, 2e-4)
    h = 2e-4 / p.substeps
    assert p.omega_gear_max * h <= 0.25 < p.omega_gear_max * 2e-4 / (p.substeps - 1)
    # the link bias twice per tick on an elastic plant, once on a rigid one
    assert kernels.bias_every(p.model, p.substeps) == (p.substeps + 1) // 2
    r = Plant(robot, PlantConfig(elastic=False, integrator="multirate"))
    assert kernels.bias_every(r.model, 2) == 2


def test_an_unknown_integrator_is_one_clear_error(robot):
    with pytest.raises(adrcarm.ConfigError, match="integrator"):
        Plant(robot, PlantConfig(integrator="rk4"))
