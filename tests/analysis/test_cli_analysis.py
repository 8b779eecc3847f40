"""`adrcarm analyze` and `adrcarm tune` through the command line (small, fast cases)."""

from __future__ import annotations

import json
import warnings

from adrcarm.cli import main

warnings.filterwarnings("ignore", message=".*Nyquist.*")


def test_analyze_writes_the_summary_schema(tmp_path, capsys):
    rc = main(["analyze", "--out", str(tmp_path), "--joints", "4", "--no-figures"])
    assert rc == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    d = s["joints"]["4"]
    assert set(d) == {"adrc", "pi"}
    for kind in ("adrc", "pi"):
        for key in ("phase_margin_deg", "gain_margin_db", "delay_margin_s", "peak_sensitivity_db",
                    "velocity_bandwidth_rad_s", "position_bandwidth_rad_s", "spectral_radius"):
            assert key in d[kind]
    assert any(r["statement"].startswith("ADRC") for r in s["stability_statements"])
    assert "| 4 |" in (tmp_path / "summary.md").read_text()


def test_tune_refuses_a_bad_target_with_one_line(tmp_path, capsys):
    rc = main(["tune", "--out", str(tmp_path), "--pm", "-5", "--no-circle"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "--pm" in err and "-5" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "tuned.toml").exists()


def test_analyze_refuses_an_unknown_controller(tmp_path, capsys):
    rc = main(["analyze", "--out", str(tmp_path), "--controllers", "lqr", "--no-figures"])
    assert rc == 2
    assert "lqr" in capsys.readouterr().err
