"""--out: checked before any work, locked against a second run, replaced as a set, user's umask."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
import time

import pytest

from _cli_util import cli_env, run_cli, snapshot
from adrcarm._infra.outdir import LOCK_NAME, MANIFEST_NAME, OutputFolder, _start_time
from adrcarm.cli import main
from adrcarm.errors import ConfigError


def _one_line_error(p, *needles):
    assert p.returncode == 2, (p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def _run_without_dac_override(args, timeout=60):
    """As root, drop the capabilities that let root ignore file modes (so mode 000 means what it says)."""
    cmd = [sys.executable, "-m", "adrcarm", *map(str, args)]
    if os.geteuid() == 0:
        if not shutil.which("capsh"):
            pytest.skip("root without capsh: cannot make a folder unreadable to this process")
        cmd = ["capsh", "--drop=cap_dac_override,cap_dac_read_search", "--", "-c", shlex.join(cmd)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=cli_env())


@pytest.mark.parametrize("mode, needle", [(0o000, "read and write"), (0o555, "read and write")])
def test_a_folder_that_cannot_be_written_is_refused_before_any_work(tmp_path, mode, needle):
    out = tmp_path / "theirs"
    out.mkdir()
    (out / "kept.txt").write_text("x")
    before = snapshot(out)
    os.chmod(out, mode)
    try:
        t0 = time.monotonic()
        p = _run_without_dac_override(["reproduce", "--quick", "--out", out, "--no-progress"])
        dt = time.monotonic() - t0
    finally:
        os.chmod(out, 0o755)
    _one_line_error(p, "--out", str(out), needle)
    assert dt < 20, "the refusal came after simulating"
    assert snapshot(out) == before


def test_an_immutable_folder_is_refused(tmp_path):
    out = tmp_path / "immutable"
    out.mkdir()
    if os.geteuid() != 0 or subprocess.run(["chattr", "+i", str(out)], capture_output=True).returncode:
        pytest.skip("chattr +i needs root on a file system that supports it")
    try:
        p = run_cli("run", "circle", "--w", "8", "--out", out, "--no-progress")
    finally:
        subprocess.run(["chattr", "-i", str(out)], check=True)
    _one_line_error(p, "--out")
    assert list(out.iterdir()) == []


def test_a_folder_in_use_by_a_live_run_is_refused_and_a_dead_runs_lock_is_taken_over(tmp_path, capsys):
    out = tmp_path / "busy"
    out.mkdir()
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / LOCK_NAME).write_text(f"{sleeper.pid} {_start_time(sleeper.pid)}\n")
        assert main(["run", "circle", "--out", str(out), "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert f"pid {sleeper.pid}" in err and "--out" in err and len(err.strip().splitlines()) == 1
        assert (out / LOCK_NAME).read_text().split()[0] == str(sleeper.pid), "another run's lock was touched"
    finally:
        sleeper.kill()
        sleeper.wait()
    # the owner is gone: its lock and its staging folder are stale and are taken over
    (out / ".partial-999999-dead").mkdir()
    (out / ".partial-999999-dead" / "half.npz").write_bytes(b"half")
    (tmp_path / ".busy.partial-olderversion").mkdir()
    with OutputFolder(out) as st:
        assert (out / LOCK_NAME).read_text().split()[0] == str(os.getpid())
        assert st.tmp.parent == out
        assert not (out / ".partial-999999-dead").exists()
        assert not (tmp_path / ".busy.partial-olderversion").exists()
        with pytest.raises(ConfigError, match="no other run"):
            OutputFolder(out)  # the same folder twice in one process
    assert not (out / LOCK_NAME).exists() and not st.tmp.exists()


def test_a_pid_reused_by_another_process_does_not_hold_the_lock(tmp_path):
    out = tmp_path / "reused"
    out.mkdir()
    (out / LOCK_NAME).write_text(f"{os.getppid()} 1\n")  # a live pid, but not started at tick 1
    with OutputFolder(out):
        pass


def test_a_run_replaces_the_previous_runs_files_and_keeps_the_users(out_with_a_previous_run, capsys):
    out = out_with_a_previous_run  # an older folder: no list of files, a stale runs/*.npz
    old = os.umask(0o022)
    try:
        assert main(["run", "fig10", "--quick", "--controller", "pi", "--out", str(out), "--no-progress"]) == 0
        first = set(p.name for p in (out / "runs").iterdir())
        assert first == {"paper_pi_w8.npz", "paper_pi_w8.csv"}, "the older run's NPZ was left beside the new"
        assert (out / "notes.txt").read_text() == "the user's own file\n"
        assert json.loads((out / "summary.json").read_text())["experiment"] == "fig10"
        listed = (out / MANIFEST_NAME).read_text().split()
        assert "runs/paper_pi_w8.npz" in listed and "notes.txt" not in listed
        # a second run with another controller: the first run's files go, not the user's
        assert main(["run", "fig10", "--quick", "--controller", "adrc", "--out", str(out), "--no-progress"]) == 0
    finally:
        os.umask(old)
    assert set(p.name for p in (out / "runs").iterdir()) == {"paper_adrc_w8.npz", "paper_adrc_w8.csv"}
    assert (out / "notes.txt").exists()
    assert not [p for p in out.iterdir() if p.name.startswith((".partial-", LOCK_NAME))]
    # every file written with the umask (0644), not mkstemp's 0600
    modes = {p.suffix: p.stat().st_mode & 0o777 for p in out.rglob("*") if p.is_file() and p.name != "notes.txt"}
    assert set(modes.values()) == {0o644}, modes
    capsys.readouterr()


@pytest.mark.parametrize("kind", ["file", "file-on-the-way", "fifo", "too-long-name", "too-long-path", "empty"])
def test_bad_out_paths_are_refused_with_one_line(tmp_path, capsys, kind):
    f = tmp_path / "afile"
    f.write_text("x")
    if kind == "file":
        out = str(f)
    elif kind == "file-on-the-way":
        out = str(f / "sub")
    elif kind == "fifo":
        out = str(tmp_path / "pipe")
        os.mkfifo(out)
    elif kind == "too-long-name":
        out = str(tmp_path / ("n" * 300))
    elif kind == "too-long-path":
        out = str(tmp_path / "/".join(["d" * 200] * 25))
    else:
        out = ""
    for argv in (["reproduce", "--quick", "--out", out, "--no-progress"],
                 ["run", "circle", "--out", out, "--no-progress"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "--out" in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert f.read_text() == "x" and sorted(p.name for p in tmp_path.iterdir()) <= ["afile", "pipe"]


# ------------------------------------------------------------ adrcarm analyze and adrcarm tune
ANALYZE = ["analyze", "--joints", "4", "--no-figures"]
TUNE = ["tune", "--poses", "0", "--no-circle"]


@pytest.mark.parametrize("argv, work", [(ANALYZE, "adrcarm.analysis.analyze.analyze"),
                                        (TUNE, "adrcarm.analysis.tune.tune")])
def test_analyze_and_tune_refuse_a_folder_a_live_run_holds_before_any_work(tmp_path, capsys, monkeypatch,
                                                                           argv, work):
    def started(*a, **k):
        raise AssertionError("the work started in a locked folder")

    monkeypatch.setattr(work, started)
    out = tmp_path / "busy"
    out.mkdir()
    (out / "summary.json").write_text('{"previous": true}\n')
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / LOCK_NAME).write_text(f"{sleeper.pid} {_start_time(sleeper.pid)}\n")
        before = snapshot(out)
        assert main([*argv, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert f"pid {sleeper.pid}" in err and "--out" in err and len(err.strip().splitlines()) == 1, err
        assert snapshot(out) == before
    finally:
        sleeper.kill()
        sleeper.wait()


@pytest.mark.parametrize("argv, work", [(ANALYZE, "adrcarm.analysis.analyze.analyze"),
                                        (TUNE, "adrcarm.analysis.tune.tune")])
def test_analyze_and_tune_refuse_an_empty_out_with_one_line(tmp_path, capsys, monkeypatch, argv, work):
    """``--out ''`` is refused as by the other commands, not taken for the current folder."""
    def started(*a, **k):
        raise AssertionError("the work started with --out ''")

    monkeypatch.setattr(work, started)
    monkeypatch.chdir(tmp_path)
    assert main([*argv, "--out", ""]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "empty path" in err and len(err.strip().splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == [], "the current folder was written to"


class _Tuned:
    """What ``tune`` returns, as far as the command reads it before the circle (with the tables
    ``_table2_rows`` draws from it left out)."""

    robot, wall_time_s, poses, joints = "JR605", 0.0, [None], []

    def by_kind(self, kind):
        return [None] * 6


def test_a_tune_whose_file_fails_its_own_check_leaves_out_as_it_was(out_with_a_previous_run, capsys,
                                                                     monkeypatch):
    import adrcarm.analysis.tune as T

    out = out_with_a_previous_run
    before = snapshot(out)
    monkeypatch.setattr(T, "tune", lambda *a, **k: _Tuned())
    monkeypatch.setattr(T, "tuned_toml", lambda tu: "[adrc]\nbeta1 = [10.0, 10.0]\n")  # 2 joints of 6
    assert main([*TUNE, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    line = err.strip()
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert f"{out / 'tuned.toml'} (not written)" in line and "beta1" in line, line
    assert snapshot(out) == before, "a failed tune changed --out"


def test_a_tune_whose_circle_fails_leaves_out_as_it_was(out_with_a_previous_run, monkeypatch):
    """tuned.toml passed its check and sits in the staging folder; the circle's failure takes it away."""
    import adrcarm.analysis.tune as T
    import adrcarm.cli.tune as C

    out = out_with_a_previous_run
    before = snapshot(out)
    seen = []
    monkeypatch.setattr(T, "tune", lambda *a, **k: _Tuned())
    monkeypatch.setattr(T, "tuned_toml", lambda tu: "[adrc]\n[pi]\n")  # the default gains: passes the check
    monkeypatch.setattr(C, "_table2_rows", lambda tu: [])

    def circle(path, robot, workers=2):
        seen.append(path.read_text())
        raise RuntimeError("a circle run failed")

    monkeypatch.setattr(C, "_circle", circle)
    with pytest.raises(RuntimeError, match="circle run failed"):
        main(["tune", "--out", str(out)])
    assert seen and "[adrc]" in seen[0], "the circle never got the tuned file"
    assert snapshot(out) == before, "a failed tune changed --out"


def test_analyze_replaces_its_previous_files_as_a_set_and_keeps_the_users(out_with_a_previous_run, capsys):
    out = out_with_a_previous_run  # an older folder: no list of files, a stale runs/*.npz
    assert main(["analyze", "--joints", "4", "--out", str(out)]) == 0
    first = {p.name for p in out.iterdir()}
    assert first == {"notes.txt", MANIFEST_NAME, "summary.json", "summary.md", "loops_joint4.png",
                     "loops_joint4.svg", "closed_loop_joint4.png", "closed_loop_joint4.svg"}, first
    assert json.loads((out / "summary.json").read_text())["joints"].keys() == {"4"}
    listed = (out / MANIFEST_NAME).read_text().split()
    assert "loops_joint4.png" in listed and "notes.txt" not in listed
    # a second run with other joints and no figures: the first run's figures go, not the user's file
    assert main(["analyze", "--joints", "5", "--no-figures", "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} == {"notes.txt", MANIFEST_NAME, "summary.json", "summary.md"}
    assert json.loads((out / "summary.json").read_text())["joints"].keys() == {"5"}
    assert (out / "notes.txt").read_text() == "the user's own file\n"
    capsys.readouterr()


def test_a_failed_analyze_leaves_out_as_it_was(out_with_a_previous_run, capsys):
    """--measure is checked once the models are built, after summary.json and the figures were drawn."""
    out = out_with_a_previous_run
    before = snapshot(out)
    assert main(["analyze", "--joints", "4", "--measure", "9", "--out", str(out)]) == 2
    assert "--measure" in capsys.readouterr().err
    assert snapshot(out) == before
