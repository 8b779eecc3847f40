"""Fuzz suite: generated bad robot files, controller files and API calls must be refused cleanly.

The cases come from mutation rules (tests/fuzz/_fuzz_cases.py) and from hypothesis strategies
(derandomised); they run in child processes (tests/fuzz/_fuzz_worker.py), many per process, so
that a segmentation fault in Pinocchio or a hang kills one child and names the case instead of
taking pytest down. A case fails on a traceback, a death by signal, a hang (timeout), a message
that is not one line naming the file, or a silent acceptance of what must be refused.

Default tier: a seeded sample of the leaf mutations plus every named, file-level, special and
API case (about 1500 cases, ~25 s on two cores). ``-m fuzz_long``: every generated case (about
3500) and the ``python -m adrcarm robot FILE`` tier, one interpreter per case.
"""

from __future__ import annotations

import collections
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from _fuzz_cases import all_cases, cli_cases, hooked_cases, robot_file_cases

HERE = Path(__file__).resolve().parent
SRC = HERE.parents[1] / "src"
WORKER = HERE / "_fuzz_worker.py"
#: a case that takes longer than this is a hang (the slowest legitimate case takes ~1 s)
CASE_TIMEOUT = 30.0
#: cases per child process (one interpreter start, ~1.5 s, serves them all)
BATCH = 400

_EXPECT = {"refuse": {"refused"}, "warn": {"warned"}, "accept": {"accepted"}, "ok": {"ok"}}


def run_cases(cases, tmp_path, timeout=CASE_TIMEOUT):
    """Outcome dict per case, running them in child processes; a child that dies by a signal or
    hangs is reported for the case it was running and a new child continues after it."""
    path = tmp_path / "cases.json"
    path.write_text(json.dumps(cases))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(SRC), str(HERE)]),
               NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1")
    results: dict[int, dict] = {}
    start = 0
    while start < len(cases):
        stop = min(len(cases), start + BATCH)
        sub = tmp_path / f"cases-{start}.json"
        sub.write_text(json.dumps(cases[:stop]))
        proc = subprocess.Popen([sys.executable, str(WORKER), str(sub), str(start)], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        running = None
        try:
            out, err = proc.communicate(timeout=timeout * (stop - start))
            hung = False
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
            hung = True
        for line in out.splitlines():
            if line.startswith("START "):
                running = int(line.split()[1])
            elif line.startswith("RESULT "):
                r = json.loads(line[7:])
                results[r.pop("i")] = r
                running = None
        if running is not None:   # the child died (or hung) inside this case
            if hung:
                results[running] = {"outcome": "hang", "message": f"no result within {timeout} s"}
            else:
                results[running] = {"outcome": "signal" if proc.returncode < 0 else "crash",
                                    "message": f"exit {proc.returncode}: {err[-500:]}"}
            start = running + 1
        elif len(results) >= stop or all(i in results for i in range(start, stop)):
            start = stop
        else:  # died between cases (e.g. at import): report the first missing one
            missing = next(i for i in range(start, stop) if i not in results)
            results[missing] = {"outcome": "crash", "message": f"exit {proc.returncode}: {err[-500:]}"}
            start = missing + 1
    return results


def _report(cases, results):
    table = collections.defaultdict(collections.Counter)
    bad = []
    for i, c in enumerate(cases):
        r = results.get(i, {"outcome": "missing"})
        table[c["cat"]][r["outcome"]] += 1
        if r["outcome"] == "skipped":
            continue
        if r["outcome"] not in _EXPECT[c["expect"]]:
            bad.append(f"[{c['cat']}] {c['id']}: expected {c['expect']}, got {r['outcome']}: "
                       f"{r.get('error', '')} {r.get('message', '')[:300]}")
    lines = [f"{cat}: {sum(cnt.values())} cases: " + ", ".join(f"{k} {v}" for k, v in sorted(cnt.items()))
             for cat, cnt in sorted(table.items())]
    print("\nfuzz outcomes\n  " + "\n  ".join(lines))
    return bad


#: leaf mutations per file category in the default tier (seeded sample; all in -m fuzz_long)
DEFAULT_SAMPLE = 700


def _check_tier(cases, tmp_path):
    results = run_cases(cases, tmp_path)
    bad = _report(cases, results)
    assert not bad, f"{len(bad)} of {len(cases)} cases failed:\n" + "\n".join(bad[:60])
    for i, c in enumerate(cases):
        if "hypothesis" in c:   # the strategies hit both sides of every check
            assert results[i]["refused"] > 50 and results[i]["valid"] > 20, results[i]


def test_fuzz_default_tier(tmp_path):
    cases = all_cases(sample=DEFAULT_SAMPLE)
    assert len([c for c in cases if c["cat"] == "robot_file"]) >= 300
    assert len([c for c in cases if c["cat"] == "controller_file"]) >= 300
    _check_tier(cases, tmp_path)


@pytest.mark.fuzz_long
def test_fuzz_long_tier(tmp_path):
    _check_tier(all_cases(), tmp_path)


def test_worker_reports_a_segfault_and_continues(tmp_path):
    # the harness itself: a case that kills its process by SIGSEGV is reported as "signal" and
    # the cases after it still run in a new child
    cases = [{"cat": "api", "id": "ok", "expr": "r.fk(q)", "expect": "accept"},
             {"cat": "api", "id": "segv", "expr": "__import__('os').kill(__import__('os').getpid(), 11)",
              "expect": "refuse"},
             {"cat": "api", "id": "after", "expr": "r.fk(np.full(6, np.nan))", "expect": "refuse"}]
    results = run_cases(cases, tmp_path)
    assert results[0]["outcome"] == "accepted"
    assert results[1]["outcome"] == "signal"
    assert results[2]["outcome"] == "refused"


def test_controller_constructors_refuse_the_wrong_config(tmp_path):
    cases = hooked_cases()
    results = run_cases(cases, tmp_path)
    bad = _report(cases, results)
    assert not bad, "\n".join(bad)


@pytest.mark.fuzz_long
def test_fuzz_cli_robot_tier(tmp_path):
    cases = cli_cases(robot_file_cases(), 40)
    results = run_cases(cases, tmp_path, timeout=90.0)
    bad = _report(cases, results)
    assert not bad, "\n".join(bad)
