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
from adrcarm.study.rows import metric_columns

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
        ignored = lambda: signal.getsignal(signal.SIGINT) is signal.SIG_IGN   # noqa: E731
        before = client.run(ignored)      # as the workers inherit it from this process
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
        # the study leaves the signal handling of workers that are not its own alone: the worker
        # it did not kill as it was, the one the nanny restarted as its first was
        after = client.run(ignored)
        assert len(set(before.values())) == 1 and set(after.values()) == set(before.values()), (before, after)
    _same_rows(study, pd.read_parquet(tmp_path / "runs"), ref)


def test_the_scheduler_option_of_the_command_line(study_file, reference, tmp_path):
    """``adrcarm study FILE --scheduler ADDRESS`` (the command a cluster user types) on a cluster
    started here: every row once with the serial run's numbers, the cluster named in the output,
    a rerun that finds every run stored, and --workers refused beside --scheduler."""
    from dask.distributed import LocalCluster

    study, ref = reference
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        addr = cluster.scheduler_address
        p = _cli(study_file, "--out", tmp_path, "--scheduler", addr)
        out, err = p.communicate(timeout=180)
        assert p.returncode == 0, err
        assert "20 runs now, 0 already stored" in out
        _same_rows(study, pd.read_parquet(tmp_path / "runs"), ref)
        again = _cli(study_file, "--out", tmp_path, "--scheduler", addr)
        out, err = again.communicate(timeout=180)
        assert again.returncode == 0, err
        assert "0 runs now, 20 already stored" in out
        both = _cli(study_file, "--out", tmp_path / "x", "--scheduler", addr, "--workers", 2)
        out, err = both.communicate(timeout=60)
        assert both.returncode == 2 and err.count("\n") == 1 and "--workers" in err and "--scheduler" in err
        assert not (tmp_path / "x").exists()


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


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signal masks, /proc")
def test_the_workers_of_the_studys_own_cluster_ignore_sigint():
    """Blocked from their start (inherited), ignored once they run (the worker plugin): a SIGINT
    sent to a worker leaves it serving. The same plugin keeps Dask's shutdown noise off stderr."""
    from adrcarm.study.executors import DaskExecutor

    ex = DaskExecutor(workers=1)
    try:
        (pid,) = ex.client.run(os.getpid).values()
        assert list(ex.client.run(signal.getsignal, signal.SIGINT).values()) == [signal.Handlers.SIG_IGN]
        assert signal.SIGINT in next(iter(ex.client.run(signal.pthread_sigmask, signal.SIG_BLOCK, []).values()))
        os.kill(pid, signal.SIGINT)
        time.sleep(0.5)
        assert list(ex.client.run(os.getpid).values()) == [pid]
        # and Dask's close-time heartbeat failure (a logged traceback) does not reach stderr
        import logging

        from adrcarm.study._dask_worker import HEARTBEAT_FAILURE

        def passes(msg):
            return logging.getLogger("distributed.worker").filter(
                logging.LogRecord("distributed.worker", logging.ERROR, __file__, 1, msg, None, None))

        assert list(ex.client.run(passes, HEARTBEAT_FAILURE + ".").values()) == [False]
        assert list(ex.client.run(passes, "Compute Failed").values()) == [True]
    finally:
        ex.close()


#: a worker preload that holds the cluster's start: it records the worker's SIGINT state, then sleeps
SLOW_START = """
import os, pathlib, signal, time

def dask_setup(worker):
    state = f"{signal.getsignal(signal.SIGINT) is signal.SIG_IGN} {signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, [])}"
    tmp = pathlib.Path(MARKS + ".tmp", str(os.getpid()))   # written whole, then moved in: the
    tmp.write_text(state)                                   # test reads a mark as soon as it is there
    os.replace(tmp, pathlib.Path(MARKS, str(os.getpid())))
    time.sleep(60)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signal masks, /proc")
@pytest.mark.parametrize("folder, how", [("new", "Ctrl-C"), ("a user's", "Ctrl-C"), ("new", "SIGTERM")])
def test_ctrl_c_while_the_cluster_starts_stops_at_once_and_leaves_out_as_it_was(study_file, tmp_path, folder, how):
    """Ctrl-C to the process group (or SIGTERM to the study process alone) while the LocalCluster's
    workers start (held up by a slow preload): the study stops within 2 s with one line (not after the cluster is up), the
    starting workers go with it, --out is as it was."""
    import json

    marks, pre = tmp_path / "marks", tmp_path / "slow_start.py"
    marks.mkdir()
    (tmp_path / "marks.tmp").mkdir()
    pre.write_text(f"MARKS = {str(marks)!r}\n" + SLOW_START)
    out = tmp_path / "out"
    if folder != "new":
        out.mkdir()
        (out / "notes.txt").write_text("the user's own file\n")
    before = _tree(tmp_path, pre, marks, tmp_path / "marks.tmp")
    env = {**ENV, "DASK_DISTRIBUTED__WORKER__PRELOAD": json.dumps([str(pre)])}
    p = subprocess.Popen([sys.executable, "-m", "adrcarm", "study", str(study_file), "--out", str(out),
                          "--workers", "2", "--no-progress"], env=env, start_new_session=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 90
    while not list(marks.iterdir()) and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.02)
    assert list(marks.iterdir()), f"no worker started: {p.poll()} {p.stderr.read() if p.poll() is not None else ''}"
    t0 = time.monotonic()
    if how == "Ctrl-C":
        os.killpg(p.pid, signal.SIGINT)               # what a terminal does
    else:
        os.kill(p.pid, signal.SIGTERM)
    try:
        _, err = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        pytest.fail(f"the study did not answer {how} while its cluster started")
    dt = time.monotonic() - t0
    status, said = (130, "interrupted") if how == "Ctrl-C" else (143, "stopped by SIGTERM")
    assert p.returncode == status, err
    assert dt < 2.0, f"{dt:.2f} s"
    lines = err.strip().splitlines()
    assert len(lines) == 1 and f"{said} before any run was stored" in lines[0] and "Traceback" not in err, err
    for m in marks.iterdir():                      # what the starting workers saw of SIGINT
        ignored, blocked = m.read_text().split()
        assert "True" in (ignored, blocked), f"worker {m.name}: SIGINT neither ignored nor blocked"
    workers = [int(m.name) for m in marks.iterdir()]
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.05)
    assert not [w for w in workers if _alive(w)], "starting workers outlived the study"
    assert _tree(tmp_path, pre, marks, tmp_path / "marks.tmp") == before


def _tree(root, *leave_out):
    return sorted((str(q.relative_to(root)), q.read_bytes() if q.is_file() else None) for q in root.rglob("*")
                  if not any(x in (q, *q.parents) for x in leave_out))


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
