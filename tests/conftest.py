"""Fixtures shared across the test folders."""

import pytest

from adrcarm.cli import main


@pytest.fixture(scope="session")
def quick_out(tmp_path_factory):
    """The output of one ``adrcarm reproduce --quick``, shared by every test that reads it."""
    out = tmp_path_factory.mktemp("repro") / "out"
    assert main(["reproduce", "--out", str(out), "--quick", "--no-progress"]) == 0
    return out
