"""Ctrl-C and SIGTERM stop ``adrcarm reproduce``, ``analyze`` and ``tune`` within 2 s, workers
included, and leave --out as it was.

Each test starts the command in its own session, waits until it works (``reproduce --quick``'s
two worker processes, the circle runs of ``tune``, or the staging folder of a command working in
its main process), sends the signal, and measures the time until the main process has exited.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from _cli_util import cli_env, processes_in_group, snapshot

LIMIT_S = 2.0

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def _workers_run(p, out) -> bool:
    """Both worker processes run (they are the main process's children)."""
    return len(processes_in_group(p.pid)) >= 3


def _staging_exists(p, out) -> bool:
    """The command holds --out and builds its files (its work runs in the main process)."""
    return out.is_dir() and any(q.name.startswith(".partial-") for q in out.iterdir())


def _start(out, command=("reproduce", "--quick", "--no-progress"), ready=_workers_run, wait_s=60):
    p = subprocess.Popen([sys.executable, "-m", "adrcarm", *command, "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=cli_env(), start_new_session=True)
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        if ready(p, out):
            break
        if p.poll() is not None:
            pytest.fail(f"{command[0]} ended before it was interrupted: {p.communicate()}")
        time.sleep(0.1)
    else:
        os.killpg(p.pid, signal.SIGKILL)
        pytest.fail(f"{command[0]} never got to {ready.__doc__}")
    time.sleep(1.0)  # into the work
    return p


def _stop_and_time(p, send) -> tuple[float, str]:
    t0 = time.monotonic()
    send()
    try:
        _, err = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        pytest.fail("still running 30 s after the signal")
    dt = time.monotonic() - t0
    # the workers go with the main process
    deadline = time.monotonic() + 1.0
    while processes_in_group(p.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = processes_in_group(p.pid)
    if left:
        os.killpg(p.pid, signal.SIGKILL)
    assert not left, f"processes left behind: {left}"
    print(f"exit {dt:.2f} s after the signal")
    return dt, err


def _check_out(out, before):
    assert snapshot(out) == before, "the output folder changed"
    assert not [p for p in out.parent.iterdir() if ".partial-" in p.name]


def test_ctrl_c_to_the_process_group_stops_within_2_s(out_with_a_previous_run):
    out = out_with_a_previous_run
    before = snapshot(out)
    p = _start(out)
    dt, err = _stop_and_time(p, lambda: os.killpg(p.pid, signal.SIGINT))  # what a terminal sends
    assert p.returncode == 130, err
    assert dt < LIMIT_S, f"{dt:.2f} s"
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    _check_out(out, before)


def test_sigterm_to_the_main_process_alone_takes_the_workers_with_it(out_with_a_previous_run):
    out = out_with_a_previous_run
    before = snapshot(out)
    p = _start(out)
    dt, err = _stop_and_time(p, lambda: os.kill(p.pid, signal.SIGTERM))
    assert p.returncode == 128 + signal.SIGTERM, err
    assert dt < LIMIT_S, f"{dt:.2f} s"
    assert "SIGTERM" in err and "Traceback" not in err
    _check_out(out, before)


def test_a_second_ctrl_c_stops_at_once_and_the_next_run_cleans_up(tmp_path):
    out = tmp_path / "out"
    p = _start(out)

    def twice():
        os.killpg(p.pid, signal.SIGINT)
        time.sleep(0.02)
        os.killpg(p.pid, signal.SIGINT)

    dt, err = _stop_and_time(p, twice)
    assert p.returncode == 130, err
    assert dt < LIMIT_S, f"{dt:.2f} s"
    assert "Traceback" not in err
    # a stopped-at-once run may leave its staging folder and lock; the next run takes them over
    # (tested without simulating anything: a bad --config stops right after the folder checks)
    if out.exists():
        from adrcarm._infra.outdir import OutputFolder

        with OutputFolder(out):
            pass
        assert not [q for q in out.iterdir() if q.name.startswith((".partial-", ".adrcarm.lock"))]


def test_workers_die_with_a_killed_main_process_and_the_next_run_cleans_up(tmp_path):
    """SIGKILL cannot be handled: the workers go by PR_SET_PDEATHSIG, the leftovers by the next run."""
    out = tmp_path / "out"
    p = _start(out)
    p.kill()
    p.communicate(timeout=30)
    deadline = time.monotonic() + 2.0
    while processes_in_group(p.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = processes_in_group(p.pid)
    if left:
        os.killpg(p.pid, signal.SIGKILL)
    assert not left, f"workers outlived their killed parent: {left}"
    assert [q.name for q in out.iterdir() if q.name.startswith(".partial-")], "expected a stale staging folder"
    from adrcarm._infra.outdir import OutputFolder

    with OutputFolder(out):  # the dead run's lock and staging folder are taken over and removed
        assert len([q for q in out.iterdir() if q.name.startswith(".partial-")]) == 1
    assert not [q for q in out.iterdir() if q.name.startswith((".partial-", ".adrcarm.lock"))]


#: the command, what it is doing when the signal comes, how the signal is sent
_ANALYSIS = [
    (("analyze",), _staging_exists, "group", signal.SIGINT),
    (("analyze",), _staging_exists, "main", signal.SIGTERM),
    (("tune",), _staging_exists, "group", signal.SIGINT),       # tuning, in the main process
    (("tune",), _workers_run, "main", signal.SIGTERM),          # the circle's worker processes
]


@pytest.mark.parametrize("command, ready, to, signum", _ANALYSIS,
                         ids=["analyze-ctrl-c", "analyze-sigterm", "tune-ctrl-c", "tune-circle-sigterm"])
def test_analyze_and_tune_stop_within_2_s_and_leave_out_as_it_was(out_with_a_previous_run, command, ready,
                                                                  to, signum):
    out = out_with_a_previous_run
    before = snapshot(out)
    p = _start(out, command, ready, wait_s=300)  # tune's circle starts after the tuning (20-60 s)
    send = (lambda: os.killpg(p.pid, signum)) if to == "group" else (lambda: os.kill(p.pid, signum))
    dt, err = _stop_and_time(p, send)
    assert p.returncode == 128 + signum, err
    assert dt < LIMIT_S, f"{dt:.2f} s"
    assert signal.Signals(signum).name in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    _check_out(out, before)
