"""Factors, distributions and designs against scipy.stats and the samplers' defining properties."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats

from adrcarm.errors import ConfigError
from adrcarm.study.design import Factor, build_design, parse_factor, unit_design


def test_uniform_and_log_uniform_quantiles_by_hand():
    u = np.array([0.0, 0.25, 0.5, 1.0])
    f = parse_factor("s.toml", "plant.payload.mass", {"dist": "uniform", "low": 0.0, "high": 6.0})
    assert_allclose(f.from_unit(u), [0.0, 1.5, 3.0, 6.0], atol=1e-9)
    g = parse_factor("s.toml", "plant.friction_scale", {"dist": "log-uniform", "low": 0.5, "high": 2.0})
    # log-uniform: the median is the geometric mean, the quartiles are 0.5 * 4^(1/4), 0.5 * 4^(3/4)
    assert_allclose(g.from_unit([0.25, 0.5, 0.75]), [0.5 * 4 ** 0.25, 1.0, 0.5 * 4 ** 0.75], rtol=1e-12)


def test_truncated_normal_stays_inside_and_matches_scipy():
    f = parse_factor("s.toml", "k", {"dist": "normal", "mean": 1.0, "std": 0.2, "low": 0.7, "high": 1.5})
    x = np.array(f.from_unit(np.linspace(0, 1, 2001)))
    assert x.min() >= 0.7 and x.max() <= 1.5
    ref = stats.truncnorm((0.7 - 1.0) / 0.2, (1.5 - 1.0) / 0.2, loc=1.0, scale=0.2)
    assert_allclose(f.from_unit([0.1, 0.5, 0.9]), ref.ppf([0.1, 0.5, 0.9]), rtol=1e-12)
    # unbounded: the plain normal's quantiles
    g = parse_factor("s.toml", "k", {"dist": "normal", "mean": 0.0, "std": 2.0})
    assert_allclose(g.from_unit([0.975]), [2.0 * 1.959963984540054], rtol=1e-9)


def test_choice_gives_equal_probability_cells():
    f = parse_factor("s.toml", "plant.encoder_bits", {"dist": "choice", "values": [14, 16, 17]})
    u = (np.arange(300) + 0.5) / 300
    vals, counts = np.unique(f.from_unit(u), return_counts=True)
    assert vals.tolist() == [14, 16, 17] and counts.tolist() == [100, 100, 100]


def test_latin_hypercube_is_one_point_per_stratum():
    u = unit_design("lhs", 3, 50, seed=4)
    for j in range(3):
        assert sorted(np.floor(u[:, j] * 50).astype(int)) == list(range(50))


def test_sobol_and_saltelli_sizes_and_reproducibility():
    a = unit_design("sobol", 4, 64, seed=1)
    assert a.shape == (64, 4) and np.array_equal(a, unit_design("sobol", 4, 64, seed=1))
    # a scrambled Sobol' set of 2^m points has exactly one point per dyadic interval in each dimension
    assert sorted(np.floor(a[:, 2] * 64).astype(int)) == list(range(64))
    s = unit_design("saltelli", 3, 16, seed=1)
    assert s.shape == (16 * (3 + 2), 3)   # N (D + 2) without second-order indices


def test_grid_factors_cross_the_samples():
    fs = (Factor("a", "uniform", (0.0, 1.0)), Factor("g", "grid", (1, 2, 3)))
    d = build_design(fs, "lhs", 5, seed=0)
    assert len(d) == 15
    assert [v["g"] for v in d.values] == [1] * 5 + [2] * 5 + [3] * 5
    # every grid point gets the same samples of the sampled factors
    assert [v["a"] for v in d.values[:5]] == [v["a"] for v in d.values[10:]]


@pytest.mark.parametrize("spec, key", [
    ({"dist": "gaussian", "mean": 0, "std": 1}, "factors.k.dist"),
    ({"dist": "uniform", "low": 2.0, "high": 1.0}, "factors.k.high"),
    ({"dist": "uniform", "low": 0.0}, "factors.k.high"),
    ({"dist": "log-uniform", "low": 0.0, "high": 1.0}, "factors.k.low"),
    ({"dist": "normal", "mean": 0.0, "std": -1.0}, "factors.k.std"),
    ({"dist": "uniform", "low": 0, "high": 1, "mean": 3}, "factors.k.mean"),
    ({"dist": "choice", "values": []}, "factors.k.values"),
    ({"dist": "choice", "values": [1, "a"]}, "factors.k.values"),
    ([], "factors.k"),
    ([1.0, 1.0], "factors.k"),
    (3.0, "factors.k"),
])
def test_bad_factor_is_one_error_naming_the_key(spec, key):
    with pytest.raises(ConfigError) as e:
        parse_factor("s.toml", "k", spec)
    assert e.value.key == key and e.value.file == "s.toml"
    assert "\n" not in str(e.value)


def test_a_quick_sobol_design_is_the_start_of_the_full_one():
    # so the rows of `--samples 64` are rows of the 1,000-sample study (same keys, same seeds)
    full = build_design((Factor("a", "uniform", (0.0, 6.0)), Factor("b", "log-uniform", (0.5, 2.0))), "sobol", 1000, 7)
    quick = build_design((Factor("a", "uniform", (0.0, 6.0)), Factor("b", "log-uniform", (0.5, 2.0))), "sobol", 64, 7)
    assert full.values[:64] == quick.values
