"""Studies on real Dask clusters: two workers, an existing scheduler, a killed worker, a killed study.

Every test checks the stored rows against one in-process (serial) run of the same study: each
planned run key exactly once, and the metric columns identical (the runs are deterministic given
their seed, wherever they run). Runs are 0.2 s of the circle, so the file takes well under a minute.
"""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from adrcarm.study import load_study, run_study
from adrcarm.study.engine import metric_columns

from _study_util import SHORT

SRC = str(Path(__file__).resolve().parents[2] / "src")
ENV = {**os.environ, "PYTHONPATH": SRC, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


@pytest.fixture(scope="module")
def study_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("study") / "short.toml"
    head = 'name = "short"\nsamples = 10\ncontrollers = ["adrc", "pi"]\nsampler = "lhs"\n'
    p.write_text(textwrap.dedent(SHORT.format(head=head, factors="", worst=0)))
    return p


@pytest.fixture(scope="module")
def reference(study_file, tmp_path_factory):
    """The study run in this process, one batch after the other."""
    out = tmp_path_factory.mktemp("serial")
    study = load_study(study_file)
    r = run_study(study, out, workers=0, progress=False)
    assert r.done == 20 and not r.failed
    return study, pd.read_parquet(out / "runs")


def _same_rows(study, got: pd.DataFrame, ref: pd.DataFrame) -> None:
    planned = sorted({r.key for r in study.runs})
    assert sorted(got["key"]) == planned            # every run, each exactly once
    cols = metric_columns(study.runs[0].spec)
    a = got.sort_values("key")[cols].to_numpy(float)
    b = ref.sort_values("key")[cols].to_numpy(float)
    np.testing.assert_array_equal(a, b)             # identical, not close: same runs, same numbers
    assert (got.sort_values("key")["seed"].to_numpy() == ref.sort_values("key")["seed"].to_numpy()).all()


def _cli(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "adrcarm", "study", *map(str, args), "--no-progress"],
                            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def test_local_cluster_with_two_workers(study_file, reference, tmp_path):
    study, ref = reference
    p = _cli(study_file, "--out", tmp_path, "--workers", 2)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    got = pd.read_parquet(tmp_path / "runs")
    _same_rows(study, got, ref)
    assert got["worker"].nunique() == 2             # both worker processes ran batches
    assert "a LocalCluster of 2 worker processes" in (tmp_path / "study.md").read_text()
    # rerunning finds everything stored and runs nothing
    r = run_study(study, tmp_path, workers=0, progress=False)
    assert r.skipped == 20 and r.done == 0
    _same_rows(study, pd.read_parquet(tmp_path / "runs"), ref)


def test_resume_after_the_study_process_is_killed(study_file, reference, tmp_path):
    study, ref = reference
    p = _cli(study_file, "--out", tmp_path, "--workers", 0)
    runs = tmp_path / "runs"
    deadline = time.monotonic() + 90
    while len(list(runs.glob("part-*.parquet"))) < 2 and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.communicate(timeout=30)
    first = pd.read_parquet(runs)                    # only complete parts are visible
    assert 0 < len(first) < 20 and first["key"].is_unique
    r = run_study(study, tmp_path, workers=0, progress=False)
    assert r.skipped == len(first) and r.done == 20 - len(first)
    _same_rows(study, pd.read_parquet(runs), ref)


def test_scheduler_address_and_a_worker_killed_mid_study(study_file, reference, tmp_path):
    """``scheduler=`` (what ``--scheduler`` passes) on a cluster started here; one of its worker
    processes is killed with SIGKILL while it runs a batch: Dask reruns that batch elsewhere."""
    from dask.distributed import Client, LocalCluster

    study, ref = reference
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        pids = client.run(os.getpid)
        box = {}
        th = threading.Thread(target=lambda: box.update(r=run_study(study, tmp_path, progress=False,
                                                                    scheduler=cluster.scheduler_address)))
        th.start()
        victim = None
        deadline = time.monotonic() + 90
        while victim is None and time.monotonic() < deadline and th.is_alive():
            busy = [w for w, tasks in client.processing().items() if any("adrcarm-batch" in str(t) for t in tasks)]
            # wait until rows have arrived, so the kill falls in the middle of the study
            if busy and list((tmp_path / "runs").glob("part-*.parquet")):
                victim = busy[0]
            time.sleep(0.02)
        assert victim is not None, "the study never had a batch under way"
        os.kill(pids[victim], signal.SIGKILL)
        th.join(timeout=120)
        r = box["r"]
        assert r.done == 20 and not r.failed and r.executor.startswith("the Dask cluster at tcp://")
    _same_rows(study, pd.read_parquet(tmp_path / "runs"), ref)


def test_ctrl_c_in_a_terminal_stops_the_study_and_keeps_complete_parts(study_file, tmp_path):
    """SIGINT to the whole process group (what Ctrl-C does): the study answers, its workers do not."""
    p = subprocess.Popen([sys.executable, "-m", "adrcarm", "study", str(study_file), "--samples", "60", "--out",
                          str(tmp_path), "--workers", "2", "--no-progress"], env=ENV, start_new_session=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 90
    while not list((tmp_path / "runs").glob("part-*.parquet")) and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130 and "interrupted; the runs finished so far are stored" in err, err
    assert "Traceback" not in err, err
    rows = pd.read_parquet(tmp_path / "runs")
    assert 0 < len(rows) < 120 and rows["key"].is_unique
