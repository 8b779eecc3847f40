"""The convergence rule of the plant's integrators (adrcarm.experiments.convergence)."""

import numpy as np
import pytest

from adrcarm.errors import ConfigError
from adrcarm.experiments import convergence as cv


def _stats(rms, mx, seeds=16, spread=0.0, seed=0):
    rng = np.random.default_rng(seed)
    col = lambda x: x * (1 + spread * rng.standard_normal(seeds))
    return np.column_stack([col(rms), col(rms), col(mx), col(mx)])


def test_the_rule_holds_an_rms_to_two_percent_and_a_maximum_to_its_bootstrap_interval():
    ref = _stats(1.0, 3.0, spread=0.2)
    same = judge_ok(ref * 1.015, ref)
    assert same == [True, True, True, True]
    assert judge_ok(ref * 1.03, ref)[:2] == [False, False]
    # the maximum's tolerance is its median's bootstrap half-width: about 1.25 sd / sqrt(n) of a
    # normal sample, 1.96 times that for 95 % -- 0.6 * 1.25 / 4 * 1.96 = 0.37 here, far above 2 %
    v = cv.judge(ref * 1.05, ref)[2]
    assert 0.15 < v.tolerance < 0.8 and v.ok
    assert not cv.judge(ref * 1.5, ref)[2].ok


def test_a_noise_free_plant_holds_a_maximum_to_two_percent():
    ref = _stats(1.0, 3.0)      # every seed the same run: an empty interval
    assert cv.median_uncertainty(ref[:, 2]) == 0.0
    assert [v.ok for v in cv.judge(ref * 1.019, ref)] == [True] * 4
    assert [v.ok for v in cv.judge(ref * 1.021, ref)] == [False] * 4


def judge_ok(stats, ref):
    return [v.ok for v in cv.judge(stats, ref)]


def test_a_run_takes_the_scheme_and_any_scenario_key():
    spec = cv.run_spec("pi", "rigid", "frozen", 3, 5, duration=0.25,
                       overrides=(("plant.command_delay_ticks", 0.25), ("plant.friction", False)))
    p = spec.plant
    assert (p.integrator, p.substeps, p.command_delay_ticks, p.friction) == ("frozen", 3, 0.25, False)
    assert spec.duration == 0.25 and spec.seed == 5
    assert cv.run_spec("pi", "paper", "aba", None, 0).plant.substeps is None
    with pytest.raises(ConfigError, match="command_delay_tick"):
        cv.run_spec("pi", "rigid", "aba", None, 0, overrides=(("plant.command_delay_tick", 1),))


#: the plant of the rule's test: the paper preset (the central consistent plant, on which the Table 2
#: loops are linearly stable; docs/plant.md), and the scheme the rule found cheapest for every
#: controller kind (docs/plant.md, the convergence rule), which the preset uses
RULE_PLANT = ("paper", ())
CHEAPEST = ("frozen", 16)
TEST_DURATION = 0.6
@pytest.mark.slow
@pytest.mark.parametrize("controller", ["adrc", "pi", "pi+ff", "adrc-leso"])
def test_the_cheapest_scheme_meets_the_rule(controller):
    # 16 paired seeds of the first TEST_DURATION s of the quick circle (the ramp and the first
    # part of the circle at 8 rad/s), against ABA at 5 us steps
    plant, overrides = RULE_PLANT
    ref = cv.seed_statistics(controller, plant, cv.REFERENCE_INTEGRATOR, cv.reference_substeps(),
                             duration=TEST_DURATION, overrides=overrides)
    st = cv.seed_statistics(controller, plant, *CHEAPEST, duration=TEST_DURATION, overrides=overrides)
    verdicts = cv.judge(st, ref)
    assert all(v.ok for v in verdicts), [(v.statistic, v.deviation, v.tolerance / v.reference) for v in verdicts]
