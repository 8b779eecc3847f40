"""Load tables equal the loads called tick by tick, edges included."""

import numpy as np
import pytest

from adrcarm.plant import loads

# ticks that land exactly on the switching instants (0.5 = 2500 ticks, 1.7 + 0.2 = 9500 ticks)
TIMES = np.arange(12_000) * 2e-4


@pytest.mark.parametrize("load", [
    loads.step(0.5, [1.0, 2.0, 3.0, 0.0, 0.0, 0.3]),
    loads.pulse(1.7, 0.2, [0.0, 20.0, -10.0, 0.0, 0.0, 0.0]),
    loads.combine(loads.step(0.5, 1.0), loads.pulse(1.7, 0.2, [0.0, 20.0, 10.0, 0.0, 0.0, 0.0])),
], ids=["step", "pulse", "sum"])
def test_table_is_the_load_at_every_tick(load):
    ref = np.array([load(float(t)) for t in TIMES])
    np.testing.assert_array_equal(load.table(TIMES), ref)
    assert ref.any() and not ref.all()      # it switched inside the window


def test_pulse_edges_are_half_open():
    p = loads.pulse(1.0, 0.5, 2.0, n=2)
    np.testing.assert_array_equal(p.table(np.array([0.999, 1.0, 1.499, 1.5])),
                                  [[0, 0], [2, 2], [2, 2], [0, 0]])


def test_plant_load_table_calls_loads_without_a_table():
    import adrcarm
    from adrcarm.plant import Plant, PlantConfig

    s = loads.combine(loads.step(0.1, 1.0), loads.sine(2.0, 3.0))
    assert not hasattr(s, "table")
    plant = Plant(adrcarm.load_robot("jr605"), PlantConfig(elastic=False), tau_load=s)
    t = TIMES[:3000]
    np.testing.assert_array_equal(plant.load_table(t), np.array([s(float(x)) for x in t]))
    plant = Plant(adrcarm.load_robot("jr605"), PlantConfig(elastic=False),
                  tau_load=loads.pulse(0.2, 0.1, 5.0))
    np.testing.assert_array_equal(plant.load_table(t)[:, 0], np.where((t >= 0.2) & (t < 0.2 + 0.1), 5.0, 0.0))
