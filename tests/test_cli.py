"""The command line: help, one-line errors naming what is wrong, nothing half-written."""

import subprocess
import sys

import pytest

from adrcarm.cli import main


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "adrcarm", *args], capture_output=True, text=True, timeout=120)


def test_help_says_what_each_command_does():
    p = run_cli("--help")
    assert p.returncode == 0
    for cmd in ("reproduce", "run", "plot", "robot"):
        assert cmd in p.stdout
    for cmd in ("reproduce", "run", "plot", "robot"):
        h = run_cli(cmd, "--help")
        assert h.returncode == 0 and "usage: adrcarm " + cmd in h.stdout


@pytest.mark.parametrize("args, needle", [
    (["run", "fig9", "--controller", "pid", "--out", "x"], "pid"),
    (["run", "fig9", "--w", "fast", "--out", "x"], "--w"),
    (["run", "fig9", "--w", "-1", "--out", "x"], "--w"),
    (["reproduce", "--quick", "--bogus"], "--bogus"),
    (["reproduce", "--out", "x", "--workers", "0"], "--workers"),
])
def test_bad_command_lines_stop_with_one_message(args, needle, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(args)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_unknown_experiment_names_the_closest_one(capsys):
    assert main(["run", "fig13", "--out", "x"]) == 2
    err = capsys.readouterr().err
    assert "fig13" in err and "fig12" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_bad_config_key_names_file_key_and_fix(tmp_path, capsys):
    cfg = tmp_path / "gains.toml"
    cfg.write_text("[adrc]\nbeta01 = 500.0\nbeta99 = 3.0\n")
    out = tmp_path / "out"
    assert main(["run", "circle", "--config", str(cfg), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "gains.toml" in err and "beta99" in err
    assert not out.exists(), "nothing may be written on a bad configuration"
    assert not list(tmp_path.glob(".out.partial-*"))


def test_bad_config_value_is_refused(tmp_path, capsys):
    cfg = tmp_path / "gains.toml"
    cfg.write_text("[pi]\nbeta1 = -5.0\n")
    assert main(["run", "circle", "--config", str(cfg), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "beta1" in err and "-5" in err


def test_missing_files_are_named(tmp_path, capsys):
    assert main(["plot", str(tmp_path / "nothing.npz")]) == 2
    assert "nothing.npz" in capsys.readouterr().err
    assert main(["run", "circle", "--config", str(tmp_path / "no.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "no.toml" in capsys.readouterr().err
    assert main(["robot", str(tmp_path / "arm.toml")]) == 2
    assert "arm.toml" in capsys.readouterr().err


def test_out_that_is_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["run", "circle", "--out", str(f), "--no-progress"]) == 2
    assert "--out" in capsys.readouterr().err
    assert f.read_text() == "x"


def test_run_one_experiment_writes_its_files(tmp_path, capsys):
    out = tmp_path / "fig10"
    assert main(["run", "fig10", "--w", "8", "--out", str(out), "--no-progress", "--workers", "1"]) == 0
    assert (out / "fig10.png").is_file() and (out / "summary.json").is_file()
    assert list((out / "runs").glob("*.csv")) and list((out / "runs").glob("*.npz"))
    assert "max Cartesian error" in capsys.readouterr().out


def test_robot_command_describes_the_jr605(capsys):
    assert main(["robot"]) == 0
    out = capsys.readouterr().out
    assert "376.5, 0.0, 331.0" in out
