"""Fixtures shared across the test folders, and how the suite shares out over pytest-xdist workers."""

import pytest

from adrcarm.cli import main

#: session fixtures too costly to build once per xdist worker: every test using one is sent to the
#: same worker (``--dist loadgroup`` in pyproject.toml), so it is built once per run
SHARED_SESSION_FIXTURES = ("quick_out",)


@pytest.hookimpl(tryfirst=True)   # before xdist reads the groups (older xdist: in this same hook)
def pytest_collection_modifyitems(config, items):
    for item in items:
        for name in SHARED_SESSION_FIXTURES:
            if name in getattr(item, "fixturenames", ()):
                item.add_marker(pytest.mark.xdist_group(name))


@pytest.fixture(scope="session")
def quick_out(tmp_path_factory):
    """The output of one ``adrcarm reproduce --quick``, shared by every test that reads it."""
    out = tmp_path_factory.mktemp("repro") / "out"
    assert main(["reproduce", "--out", str(out), "--quick", "--no-progress"]) == 0
    return out
