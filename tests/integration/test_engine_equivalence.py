"""The compiled engine reproduces the Python engine (the readable reference) on every controller
and both plant presets: 1 s of the paper's circle, every recorded signal, to 1e-9 motor rad."""

import numpy as np
import pytest

from adrcarm.experiments.scenario import Scenario
from adrcarm.plant import Plant
from adrcarm.scenario.run import build_run
from adrcarm.sim import SimOptions, simulate, simulate_batch

DURATION = 1.0


def build(controller, plant, seed=0):
    p, c, ref, _ = build_run(Scenario(controller=controller, plant=plant, seed=seed, w=2.0).spec())
    return p, c, ref


@pytest.mark.parametrize("plant", ["paper", "rigid"])
@pytest.mark.parametrize("controller", ["adrc", "adrc-leso", "adrc2", "pi", "pi+ff"])
def test_compiled_engine_equals_python_engine(controller, plant):
    out = {}
    for engine in ("python", "compiled"):
        p, c, ref = build(controller, plant)
        out[engine] = simulate(p, c, ref, duration=DURATION, options=SimOptions(), engine=engine)
        assert out[engine].meta["engine"] == engine
    a, b = out["python"], out["compiled"]
    assert a.names == b.names
    np.testing.assert_array_equal(a.time, b.time)
    assert len(a.time) == int(round(DURATION / 2e-4)) + 1
    for name in ("q_motor", "qd_motor", "y_motor"):
        assert np.abs(a[name] - b[name]).max() <= 1e-9, name          # motor rad (rad/s)
    for name in a.names:                                               # and everything else
        np.testing.assert_allclose(b[name], a[name], rtol=1e-12, atol=1e-9, err_msg=name)
    # the run moved: the comparison is not between two resting arms
    assert np.ptp(a["q_motor"], axis=0).max() > 1.0


def test_a_batch_equals_its_runs_one_by_one():
    """One compiled call over runs differing in seed and controller parameters gives each run's
    own result (the batch shares nothing but structure)."""
    runs = [build("adrc", "paper", seed=s) for s in (0, 1)]
    p2, c2, ref2 = build("adrc", "paper", seed=1)
    # a different controller parameter in the third run: a smaller current limit
    import dataclasses

    from adrcarm.control import CascadeADRC
    cfg = dataclasses.replace(c2.config, current_limit_scale=0.5)
    runs.append((p2, CascadeADRC(cfg, c2.robot, ref2, u_ff=c2.params.u_ff_table), ref2))
    batch = simulate_batch([r[0] for r in runs], [r[1] for r in runs], [r[2] for r in runs],
                           duration=0.2)
    for (pb, c, ref), res in zip(runs, batch):
        p = Plant(pb.robot, pb.config)
        single = simulate(p, type(c)(c.config, c.robot, ref, u_ff=c.params.u_ff_table), ref, duration=0.2)
        for name in single.names:
            np.testing.assert_array_equal(res[name], single[name], err_msg=name)
    assert np.abs(batch[0]["y_motor"] - batch[1]["y_motor"]).max() > 0       # seeds differ
    assert np.abs(batch[2]["i_cmd"]).max() <= 0.5 * c2.i_max.max() + 1e-12
