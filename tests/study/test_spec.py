"""Study files: planning (same samples and seeds for every controller) and one clear line per mistake."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from adrcarm.errors import ConfigError
from adrcarm.study import load_study

SRC = str(Path(__file__).resolve().parents[2] / "src")


def test_controllers_share_samples_and_noise_seeds(write_study):
    s = load_study(write_study(samples=6, controllers=("adrc", "pi", "pi+ff")))
    assert len(s.runs) == 18 and len({r.key for r in s.runs}) == 18
    by_sample = {}
    for r in s.runs:
        by_sample.setdefault(r.sample, []).append(r)
    for runs in by_sample.values():
        assert {r.controller for r in runs} == {"adrc", "pi", "pi+ff"}
        assert len({r.seed for r in runs}) == 1 and len({tuple(sorted(r.factors.items())) for r in runs}) == 1
        # the factor values reached the resolved run
        assert all(r.spec.plant.payload_mass == r.factors["plant.payload.mass"] for r in runs)
        assert all(r.spec.plant.friction_scale == r.factors["plant.friction_scale"] for r in runs)
        assert all(r.spec.seed == r.seed and r.spec.duration == 0.2 for r in runs)
    assert len({runs[0].seed for runs in by_sample.values()}) == 6   # each sample its own noise


def test_a_sampled_point_has_the_same_noise_seed_at_every_grid_point(write_study):
    # a grid factor crossed with sampled ones: the grid points differ by that factor alone
    s = load_study(write_study(samples=4, controllers=("adrc",), factors='"plant.encoder_bits" = [15, 17]'))
    assert len(s.runs) == 8
    by_point = {}
    for r in s.runs:
        point = (r.factors["plant.payload.mass"], r.factors["plant.friction_scale"])
        by_point.setdefault(point, []).append(r)
    assert len(by_point) == 4
    for runs in by_point.values():
        assert sorted(r.factors["plant.encoder_bits"] for r in runs) == [15, 17]
        assert len({r.seed for r in runs}) == 1
    assert sorted({runs[0].seed for runs in by_point.values()}) == [0, 1, 2, 3]   # scenario seed 0 + row
    # a repeated grid: each repeat its own noise, the same at every grid point
    f = write_study(samples=3, controllers=("adrc",))
    text = f.read_text().replace('sampler = "lhs"', 'sampler = "grid"')
    text = text.split("[factors]")[0] + '[factors]\n"plant.encoder_bits" = [15, 16, 17]\n'
    f.write_text(text)
    g = load_study(f)
    assert len(g.runs) == 9
    seeds = {}
    for r in g.runs:
        seeds.setdefault(r.seed, []).append(r.factors["plant.encoder_bits"])
    assert {k: sorted(v) for k, v in seeds.items()} == {0: [15, 16, 17], 1: [15, 16, 17], 2: [15, 16, 17]}


def test_same_file_plans_the_same_keys(write_study):
    p = write_study()
    assert [r.key for r in load_study(p).runs] == [r.key for r in load_study(p).runs]


BAD = [
    # (what to change in the short study, the key the error must name)
    ('"plant.payload.mas" = { dist = "uniform", low = 0, high = 1 }', "factors.plant.payload.mas"),
    ('"plant.friction_scale" = { dist = "gaussian", mean = 1, std = 0.1 }', "factors.plant.friction_scale.dist"),
    ('"plant.friction_scale" = { dist = "uniform", low = 2, high = 1 }', "factors.plant.friction_scale.high"),
    ('"plant.payload.mass" = { dist = "uniform", low = -3, high = 1 }', "factors.plant.payload.mass.low"),
    ('"controllers.adrc.beta9" = [1.0, 2.0]', "factors.controllers.adrc.beta9"),
]


@pytest.mark.parametrize("factor, key", BAD)
def test_bad_factor_lines(write_study, factor, key):
    p = write_study()
    name = factor.split(" = ")[0]
    lines = [ln for ln in p.read_text().splitlines() if not ln.startswith(name + " ")]
    p.write_text("\n".join(lines) + "\n" + factor + "\n")
    with pytest.raises(ConfigError) as e:
        load_study(p)
    assert e.value.key == key and e.value.file == str(p), str(e.value)


@pytest.mark.parametrize("head, key", [
    ("samples = 0", "samples"),
    ('sampler = "halton"', "sampler"),
    ("worst = -1", "worst"),
    ("tolerance = 0", "tolerance"),
    ('metric = "cartesian_max_eror_mm"', "metric"),
    ("sampels = 3", "sampels"),
    ('controllers = ["adrc", "lqr"]', "controllers"),
    ('engine = "fast"', "engine"),
])
def test_bad_settings(write_study, head, key):
    p = write_study()
    lines = [ln for ln in p.read_text().splitlines() if not ln.startswith(head.split(" ")[0] + " ")]
    p.write_text(head + "\n" + "\n".join(lines) + "\n")
    with pytest.raises(ConfigError) as e:
        load_study(p)
    assert e.value.key == key, str(e.value)


def test_saltelli_refuses_a_grid_and_grid_refuses_a_distribution(write_study):
    p = write_study(head='sampler = "saltelli"\n', factors='"plant.gear_stiffness_scale" = [1.0, 2.0]')
    p.write_text(p.read_text().replace('sampler = "lhs"\n', "", 1))
    with pytest.raises(ConfigError) as e:
        load_study(p)
    assert e.value.key == "factors.plant.gear_stiffness_scale" and "Sobol indices" in e.value.expected
    p.write_text(p.read_text().replace('sampler = "saltelli"', 'sampler = "grid"'))
    with pytest.raises(ConfigError) as e:
        load_study(p)
    assert e.value.key == "factors.plant.payload.mass" and "sweeps lists" in e.value.expected


@pytest.mark.parametrize("body, key", [
    ('scenario = "circel"\n[factors]\n"plant.payload.mass" = [1.0]\n', "name"),
    ('scenario = "circle"\n', "factors"),
    ('scenario = "circle"\nsamples = 0\n[factors]\n"path.w" = { dist = "uniform", low = 1, high = 2 }\n', "samples"),
])
def test_cli_prints_one_line_and_exits_2(tmp_path, body, key):
    p = tmp_path / "bad.toml"
    p.write_text(textwrap.dedent(body))
    r = subprocess.run([sys.executable, "-m", "adrcarm", "study", str(p), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, env={"PYTHONPATH": SRC, "PATH": "/usr/bin:/bin"}, timeout=60)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("adrcarm: error: ") and f"{key} = " in lines[0], r.stderr
    assert not (tmp_path / "o").exists()   # nothing written


def test_metrics_to_keep_fix_the_columns(write_study):
    from adrcarm.study.rows import row_schema

    p = write_study(head='metrics = ["contour_max_error_mm"]\n')
    s = load_study(p)
    names = row_schema(s).names
    # the analysed metric is always kept; the factors are columns named by their dotted keys
    assert [n for n in names if n.endswith("_mm") or n.endswith("_rad")] == ["cartesian_max_error_mm", "contour_max_error_mm"]
    assert {"key", "sample", "controller", "seed", "status", "diagnosis", "wall_time_s",
            "plant.payload.mass", "plant.friction_scale"} <= set(names)
    assert "real_time_factor" not in row_schema(load_study(write_study(name="all"))).names


def test_a_study_with_runs_that_would_be_refused_stops_before_running(write_study, tmp_path, capsys):
    # a factor making the feedback TD too slow for the path (check_config_for_robot): refused up
    # front with one line, not stored as failed rows that every resume would run again
    from adrcarm.cli import main
    from adrcarm.study import run_study

    p = write_study(samples=2, factors='"controllers.adrc.td_r" = [1.0e6, 1.0e4]')
    study = load_study(p)
    out = tmp_path / "out"
    with pytest.raises(ConfigError) as e:
        run_study(study, out, workers=0, progress=False)
    assert e.value.file == str(p) and e.value.key == "controllers.adrc.td_r", str(e.value)
    assert "sample" in str(e.value) and "controllers.adrc.td_r = 10000.0" in str(e.value)
    assert not out.exists()
    assert main(["study", str(p), "--out", str(out), "--workers", "0", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(p) in err and "td_r" in err, err
    assert not out.exists()
    # the same study at the default r runs
    ok = write_study(name="ok", samples=2, factors='"controllers.adrc.td_r" = [1.0e6]')
    res = run_study(load_study(ok), tmp_path / "ok", workers=0, progress=False)
    assert res.done == 2 * 2 and not res.failed
