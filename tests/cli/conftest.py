"""Fixtures of the command-line tests."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture
def out_with_a_previous_run(tmp_path) -> Path:
    """An output folder holding a user's file and what looks like a previous run."""
    out = tmp_path / "out"
    (out / "runs").mkdir(parents=True)
    (out / "notes.txt").write_text("the user's own file\n")
    (out / "summary.json").write_text('{"previous": true}\n')
    (out / "runs" / "paper_adrc_w4.npz").write_bytes(b"previous run")
    return out
