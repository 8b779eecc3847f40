"""A fuzz tier for the command line: bad command lines generated from mutation rules.

Every case must end in exit status 2 with exactly one line on stderr that starts with
"adrcarm: error:" and names the option or file -- no traceback, no signal death, no hang, no
silent acceptance (exit 0), and nothing created in the output folder.

Valid command lines are mutated by rules (:func:`cases`): wrong types, out-of-range numbers,
nan/inf, empty strings, unknown options and missing values, bad choices, and bad paths of every
kind (missing, empty, a file where a folder is wanted and the reverse, a file on the way, a FIFO,
a device, too long a name or path, non-UTF-8 bytes, damaged or incomplete result files).
Cases that cannot crash the interpreter run in-process through ``main(argv)`` (about a
millisecond each); the risky ones -- a FIFO (a reader would block forever), files unreadable to
this user, bytes that are not UTF-8 in argv -- run as subprocesses with a timeout. Hypothesis adds
random text and numbers for ``--w`` and ``--workers``.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _cli_util import cli_env
from adrcarm.cli import W_MAX, W_MIN, main
from adrcarm.sim import SimResult

OUT = "@OUT"          # placeholders filled in per test with paths inside tmp_path
NPZ = "@NPZ"
CFG = "@CFG"

BASES = {
    "run": ["run", "circle", "--w", "8", "--out", OUT, "--no-progress", "--workers", "1"],
    "reproduce": ["reproduce", "--quick", "--out", OUT, "--no-progress"],
    "plot": ["plot", NPZ, "--out", OUT],
    "robot": ["robot", "jr605"],
    "config": ["config", CFG],
}

BAD_NUMBERS = ["nan", "NaN", "inf", "-inf", "-1", "0", "-0", "1e-300", "1e300", "13", "", " ", "abc",
               "0x10", "1e", "4,5", "1/2", "99999999999999999999"]
BAD_WORKERS = ["0", "-3", "2.5", "1e3", "nan", "", "two", "65", "99999999999999999999"]
BAD_CHOICES = {"experiment": ["", "fig13", "FIG9", "fig9 ", "circle\n", "--out"],
               "--controller": ["", "pid", "ADRC", "adrc "],
               "--plant": ["", "ideal", "Paper"]}
UNKNOWN = ["--bogus", "-x", "--W", "--out-dir", "---w", "--quick=1"]
# path kinds; each becomes a value of --out, --config, the robot file, the plot result, --drives
PATH_KINDS = ["missing", "empty", "file", "dir", "file_on_the_way", "long_name", "long_path",
              "device", "nul"]


def _path_value(kind: str, tmp, want: str) -> str:
    f = tmp / "afile.toml"
    if kind == "missing":
        return str(tmp / "nothere" / ("x.npz" if want == "file" else "sub"))
    if kind == "empty":
        return ""
    if kind == "file":
        return str(f)
    if kind == "dir":
        return str(tmp / "adir")
    if kind == "file_on_the_way":
        return str(f / "below")
    if kind == "long_name":
        return str(tmp / ("n" * 300))
    if kind == "long_path":
        return str(tmp / "/".join(["d" * 200] * 25))
    if kind == "device":
        return "/dev/null"
    if kind == "nul":
        return str(tmp / "a\0b")
    raise AssertionError(kind)


def cases() -> list[tuple[str, str, list[str]]]:
    """(category, id, argv with placeholders) for every in-process case."""
    out: list[tuple[str, str, list[str]]] = []
    run = BASES["run"]
    for v in BAD_NUMBERS:
        argv = list(run)
        argv[argv.index("--w") + 1] = v
        out.append(("number", f"--w={v!r}", argv))
    for v in BAD_WORKERS:
        for base in ("run", "reproduce"):
            argv = list(BASES[base])
            if "--workers" in argv:
                argv[argv.index("--workers") + 1] = v
            else:
                argv += ["--workers", v]
            out.append(("number", f"{base} --workers={v!r}", argv))
    for opt, values in BAD_CHOICES.items():
        for v in values:
            argv = list(run)
            if opt == "experiment":
                argv[1] = v
            else:
                argv += [opt, v]
            out.append(("choice", f"{opt}={v!r}", argv))
    for base in ("run", "reproduce", "plot", "robot", "config"):
        for u in UNKNOWN:
            out.append(("unknown option", f"{base} {u}", BASES[base] + [u]))
    for base, opt in (("run", "--out"), ("run", "--w"), ("run", "--config"), ("reproduce", "--out"),
                      ("reproduce", "--config"), ("plot", "--out"), ("robot", "--drives")):
        argv = [a for a in BASES[base]]
        if opt in argv:
            argv = argv[: argv.index(opt)] + argv[argv.index(opt) + 2:]
        out.append(("missing value", f"{base} {opt} (no value)", argv + [opt]))
    out.append(("missing value", "run without --out", ["run", "circle"]))
    out.append(("missing value", "no command", []))
    out.append(("missing value", "config without a file", ["config"]))
    # paths: every kind into every path argument that does not accept it
    for kind in PATH_KINDS:
        if kind not in ("file", "dir"):
            for base in ("run", "reproduce", "plot"):
                if kind == "missing":
                    continue  # a missing --out folder is created: that is right
                argv = [(f"@PATH:{kind}:folder" if a == OUT else a) for a in BASES[base]]
                out.append(("path", f"{base} --out {kind}", argv))
    for base in ("run", "reproduce", "plot"):
        argv = [(f"@PATH:file:folder" if a == OUT else a) for a in BASES[base]]
        out.append(("path", f"{base} --out is a file", argv))
    for kind in PATH_KINDS:
        if kind == "file":
            continue
        out.append(("path", f"run --config {kind}", BASES["run"] + ["--config", f"@PATH:{kind}:file"]))
        out.append(("path", f"robot {kind}", ["robot", f"@PATH:{kind}:file"]))
        out.append(("path", f"plot result {kind}", ["plot", f"@PATH:{kind}:file", "--out", OUT]))
        out.append(("path", f"config {kind}", ["config", f"@PATH:{kind}:file"]))
    out.append(("path", "robot --drives for a TOML robot", ["robot", "jr605", "--drives", "@PATH:file:file"]))
    # result files that are not what plot needs
    for damage in ("not_zip", "empty", "truncated", "missing_signal", "nan_signal", "inf_time",
                   "short_signal", "no_eta", "config_list", "complex_signal"):
        out.append(("result file", f"plot {damage}", ["plot", f"@NPZ:{damage}", "--out", OUT]))
    return out


CASES = cases()


def _damaged_npz(tmp, damage: str) -> str:
    n, t = 50, np.linspace(0.0, 0.049, 50)
    phi = np.linspace(0, 2 * np.pi, n)
    x = np.column_stack([0.4 + 0.02 * np.cos(phi), 0.02 * np.sin(phi), np.full(n, 0.331)])
    sig = {"q_ref": np.zeros((n, 6)), "y_motor": np.zeros((n, 6)), "x_ref": x, "x_meas": x.copy()}
    cfg = {"robot": {"eta": [81.0] * 6}, "controller": {"kind": "adrc"}}
    path = tmp / f"{damage}.npz"
    if damage == "not_zip":
        path.write_bytes(b"definitely not a zip file")
        return str(path)
    if damage == "empty":
        path.write_bytes(b"")
        return str(path)
    if damage == "missing_signal":
        del sig["x_meas"]
    elif damage == "nan_signal":
        sig["y_motor"][10, 2] = np.nan
    elif damage == "inf_time":
        t = t.copy()
        t[5] = np.inf
    elif damage == "short_signal":
        sig["q_ref"] = sig["q_ref"][:-3]
    elif damage == "no_eta":
        cfg = {"controller": {"kind": "adrc"}}
    elif damage == "config_list":
        cfg = [1, 2, 3]
    elif damage == "complex_signal":
        sig["q_ref"] = sig["q_ref"] + 1j
    SimResult(time=t, signals=sig, config=cfg).save(path)
    if damage == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    return str(path)


@pytest.fixture
def world(tmp_path):
    (tmp_path / "afile.toml").write_text("[adrc]\n")
    (tmp_path / "adir").mkdir()
    (tmp_path / "out").mkdir()
    good = _damaged_npz(tmp_path, "good")
    return tmp_path, good


def _fill(argv, tmp, good_npz):
    filled = []
    for a in argv:
        if a == OUT:
            a = str(tmp / "out" / "new")
        elif a == NPZ:
            a = good_npz
        elif a == CFG:
            a = str(tmp / "adir")  # `config FOLDER`: refused
        elif a.startswith("@PATH:"):
            _, kind, want = a.split(":")
            a = _path_value(kind, tmp, want)
        elif a.startswith("@NPZ:"):
            a = _damaged_npz(tmp, a.split(":")[1])
        filled.append(a)
    return filled


def _check_refusal(code, err, argv):
    assert code != 0, f"silently accepted: {argv}"
    assert code == 2, f"exit {code} for {argv}: {err}"
    lines = err.strip().splitlines()
    assert "Traceback" not in err, err
    assert len(lines) == 1 and lines[0].startswith("adrcarm: error:"), f"{argv}: {err!r}"


@pytest.mark.parametrize("category, case_id, argv", CASES, ids=[c[1] for c in CASES])
def test_bad_command_line_is_refused_in_one_line(world, capsys, category, case_id, argv):
    tmp, good = world
    argv = _fill(argv, tmp, good)
    before = sorted(p.name for p in (tmp / "out").iterdir())
    code = main(argv)
    err = capsys.readouterr().err
    _check_refusal(code, err, argv)
    assert sorted(p.name for p in (tmp / "out").iterdir()) == before, "something was written"


def test_the_good_command_lines_the_mutations_start_from_are_accepted(world, capsys):
    """Without this the tier could pass by refusing everything (only the cheap ones are run)."""
    tmp, good = world
    assert main(_fill(BASES["plot"], tmp, good)) == 0
    assert main(BASES["robot"]) == 0
    cfg = tmp / "gains.toml"
    cfg.write_text("[adrc]\nbeta1 = 300.0\n")
    assert main(["config", str(cfg)]) == 0
    capsys.readouterr()


def test_case_counts():
    counts = Counter(c[0] for c in CASES)
    print("in-process cases:", dict(counts), "total", len(CASES))
    assert len(CASES) >= 100
    assert len({c[1] for c in CASES}) == len(CASES), "duplicate case ids"


# ------------------------------------------------------------------ risky cases: subprocesses
def _risky(tmp) -> list[tuple[str, list[str]]]:
    fifo = tmp / "pipe.toml"
    os.mkfifo(fifo)
    fifo_npz = tmp / "pipe.npz"
    os.mkfifo(fifo_npz)
    fifo_dir = tmp / "pipe_out"
    os.mkfifo(fifo_dir)
    locked = tmp / "locked.toml"
    locked.write_text("[adrc]\n")
    os.chmod(locked, 0)
    locked_npz = tmp / "locked.npz"
    locked_npz.write_bytes(b"x")
    os.chmod(locked_npz, 0)
    locked_dir = tmp / "locked_dir"
    locked_dir.mkdir()
    os.chmod(locked_dir, 0)
    out = str(tmp / "o")
    return [
        ("robot FIFO", ["robot", str(fifo)]),
        ("run --config FIFO", ["run", "circle", "--config", str(fifo), "--out", out, "--no-progress"]),
        ("reproduce --config FIFO", ["reproduce", "--quick", "--config", str(fifo), "--out", out]),
        ("plot FIFO", ["plot", str(fifo_npz), "--out", out]),
        ("config FIFO", ["config", str(fifo)]),
        ("reproduce --out FIFO", ["reproduce", "--quick", "--out", str(fifo_dir), "--no-progress"]),
        ("robot unreadable", ["robot", str(locked)]),
        ("run --config unreadable", ["run", "circle", "--config", str(locked), "--out", out, "--no-progress"]),
        ("plot unreadable", ["plot", str(locked_npz), "--out", out]),
        ("run --out unreadable folder", ["run", "circle", "--out", str(locked_dir), "--no-progress"]),
        ("plot --out below an unreadable folder", ["plot", str(locked_npz), "--out", str(locked_dir / "x")]),
        ("non-UTF-8 path", ["robot", os.fsdecode(b"/tmp/\xff\xfe.toml")]),
    ]


def test_risky_command_lines_in_subprocesses(tmp_path):
    """All at once (they mostly wait on the import), each with a 60 s timeout for a hang."""
    cmd_prefix = [sys.executable, "-m", "adrcarm"]
    drop = os.geteuid() == 0 and shutil.which("capsh")
    procs = []
    for name, argv in _risky(tmp_path):
        cmd = cmd_prefix + argv
        if drop:  # root reads mode-000 files; without these capabilities it does not
            cmd = ["capsh", "--drop=cap_dac_override,cap_dac_read_search", "--", "-c",
                   shlex.join(os.fsencode(c).decode("utf-8", "surrogateescape") for c in cmd)]
        procs.append((name, argv, subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                                   env=cli_env())))
    failures = []
    for name, argv, p in procs:
        try:
            _, err = p.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            p.kill()
            p.communicate()
            failures.append(f"{name}: hang")
            continue
        err = err.decode("utf-8", "replace")
        if p.returncode < 0:
            failures.append(f"{name}: killed by signal {-p.returncode}")
            continue
        try:
            _check_refusal(p.returncode, err, argv)
        except AssertionError as exc:
            failures.append(f"{name}: {exc}")
    print(f"subprocess cases: {len(procs)}")
    assert not failures, "\n".join(failures)
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------ hypothesis: random values
def _is_valid_speed(text: str) -> bool:
    try:
        v = float(text)
    except ValueError:
        return False
    return bool(np.isfinite(v)) and W_MIN <= v <= W_MAX


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.one_of(st.text(max_size=12), st.floats(allow_nan=True, allow_infinity=True).map(repr),
                      st.integers(-10**30, 10**30).map(str)))
def test_random_w_values_are_refused_unless_a_valid_speed(text, capsys):
    if _is_valid_speed(text):
        return  # a valid speed would run a simulation
    code = main(["run", "circle", "--w", text, "--out", "/nonexistent-adrcarm/out", "--no-progress"])
    err = capsys.readouterr().err
    _check_refusal(code, err, ["--w", text])
    assert "--w" in err


@settings(max_examples=100, deadline=None)
@given(text=st.text(max_size=8))
def test_random_worker_counts_are_refused_unless_1_to_64(text):
    from argparse import ArgumentTypeError

    from adrcarm.cli._args import workers as _workers

    try:
        v = int(text)
        ok = 1 <= v <= 64
    except ValueError:
        ok = False
    if ok:
        assert _workers(text) == int(text)
    else:
        with pytest.raises(ArgumentTypeError, match="whole number"):
            _workers(text)
