"""A worker's batch: the runs that share a compiled call go through ``simulate_batch`` and give the
rows of the same runs simulated one by one (``execute_run``), bitwise, diverged runs included; a
run that cannot be built or simulated is a failed row while the others of the batch complete."""

import dataclasses
import time

import numpy as np
import pytest

import adrcarm.sim
from adrcarm.scenario import execute_run
from adrcarm.study import load_study
from adrcarm.study import worker
from adrcarm.study.rows import TIMING
from adrcarm.study.worker import run_batch

#: a pulse of the grid factor's torque early in the 0.2 s: 1e6 N m makes the run diverge
PULSE = '"plant.loads" = [{ kind = "pulse", t0 = 0.05, width = 0.1, torque = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] }]\n'


def _with_pulse(path):
    path.write_text(path.read_text().replace("[set]\n", "[set]\n" + PULSE))
    return path


def _one_by_one(spec, key):
    """The row of a run as the study engine made it before batches: execute_run alone."""
    out = execute_run(spec, key=key)
    row = {k: v for k, v in out.metrics.to_row().items() if k not in TIMING}
    row.update(status=out.status, diagnosis=out.diagnosis)
    return row


def _assert_same(row, ref, key):
    """Every metric of ``ref`` bitwise in ``row`` (NaN where NaN), and the same outcome."""
    metrics = [k for k in ref if k not in ("status", "diagnosis")]
    assert metrics and set(metrics) <= set(row)
    np.testing.assert_array_equal(np.array([row[k] for k in metrics], float),
                                  np.array([ref[k] for k in metrics], float), err_msg=key)
    assert (row["status"], row["diagnosis"]) == (ref["status"], ref["diagnosis"])


@pytest.fixture
def calls(monkeypatch):
    """The sizes of the simulate_batch calls made."""
    sizes = []
    real = adrcarm.sim.simulate_batch

    def counted(plants, *args, **kw):
        sizes.append(len(plants))
        return real(plants, *args, **kw)

    monkeypatch.setattr(adrcarm.sim, "simulate_batch", counted)
    return sizes


@pytest.mark.parametrize("call_ticks", [None, 2000])
def test_a_batch_gives_the_rows_of_its_runs_one_by_one(write_study, calls, call_ticks, monkeypatch):
    """Each run is 1,001 ticks: at the default CALL_TICKS the six runs of a controller go in one
    call, at 2,000 in calls of two."""
    if call_ticks is not None:
        monkeypatch.setattr(worker, "CALL_TICKS", call_ticks)
    p = _with_pulse(write_study(samples=3, controllers=("adrc", "pi"),
                                factors='"plant.loads.0.torque.1" = [0.0, 1.0e6]'))
    study = load_study(p)
    runs = study.runs
    assert len(runs) == 12
    specs, keys = [r.spec for r in runs], [r.key for r in runs]
    t0 = time.perf_counter()
    rows = run_batch(specs, keys)
    elapsed = time.perf_counter() - t0
    assert sorted(calls) == ([6, 6] if call_ticks is None else [2] * 6)
    assert [r["key"] for r in rows] == keys    # in the order of the batch
    for run, row in zip(runs, rows):
        _assert_same(row, _one_by_one(run.spec, run.key), run.key)
        assert row["status"] == ("diverged" if run.factors["plant.loads.0.torque.1"] > 0 else "ok")
        assert row["wall_time_s"] > 0
    # every second of the batch is counted once, in some run's wall time
    total = sum(r["wall_time_s"] for r in rows)
    assert 0.9 * elapsed <= total <= elapsed


def test_a_run_that_fails_is_its_own_row_and_the_others_complete(write_study, calls):
    # the adrc runs at td_r = 1e4 are refused when built (a feedback TD too slow for the path);
    # one pi run has a duration the simulator refuses, inside the compiled call of its group;
    # one pi run is on the Python engine, which runs one by one
    p = write_study(samples=2, controllers=("adrc", "pi"), factors='"controllers.adrc.td_r" = [1.0e6, 1.0e4]')
    runs = load_study(p).runs
    specs, keys = [r.spec for r in runs], [r.key for r in runs]
    pis = [i for i, r in enumerate(runs) if r.controller == "pi"]
    bad, py = pis[0], pis[1]
    specs[bad] = dataclasses.replace(specs[bad], duration=float("nan"))
    specs[py] = dataclasses.replace(specs[py], engine="python", duration=0.02)
    rows = run_batch(specs, keys)
    assert [r["key"] for r in rows] == keys
    for i, (run, spec, row) in enumerate(zip(runs, specs, rows)):
        if i == bad:
            assert row["status"] == "failed" and row["diagnosis"].startswith("ConfigError") \
                and "duration" in row["diagnosis"], row
        elif run.controller == "adrc" and run.factors["controllers.adrc.td_r"] == 1.0e4:
            assert row["status"] == "failed" and "td_r" in row["diagnosis"], row
        else:
            assert row["status"] == "ok"
            _assert_same(row, _one_by_one(spec, run.key), run.key)
        assert row["wall_time_s"] > 0
    # the group holding the refused duration ran again one by one; the adrc runs that built, one call
    assert sorted(calls) == [2, 3]
