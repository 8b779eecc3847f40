"""Fixtures shared across the test folders, and how the suite shares out over pytest-xdist workers."""

import pytest

from adrcarm.cli import main

#: session fixtures too costly to build once per xdist worker: every test using one is sent to the
#: same worker (``--dist loadgroup`` in pyproject.toml), so it is built once per run
SHARED_SESSION_FIXTURES = ("quick_out",)


@pytest.hookimpl(tryfirst=True)   # before xdist reads the groups
def pytest_collection_modifyitems(config, items):
    """Mark the tests of each shared session fixture as one xdist group, and (under xdist) move
    them to the middle of the run. The quick reproduce forks worker processes that need every
    compiled kernel: first in a run with a cold numba cache, each of them compiled them all again
    while the xdist workers compiled them too (110 s instead of 25 s); by mid-run they are on disk
    or already compiled in the forking process. Every worker reorders alike, as xdist requires."""
    shared = []
    for item in items:
        names = [n for n in SHARED_SESSION_FIXTURES if n in getattr(item, "fixturenames", ())]
        for name in names:
            item.add_marker(pytest.mark.xdist_group(name))
        if names:
            shared.append(item)
    if shared and hasattr(config, "workerinput"):
        rest = [item for item in items if item not in shared]
        items[:] = rest[:len(rest) // 2] + shared + rest[len(rest) // 2:]


@pytest.fixture(scope="session")
def quick_out(tmp_path_factory):
    """The output of one ``adrcarm reproduce --quick``, shared by every test that reads it."""
    out = tmp_path_factory.mktemp("repro") / "out"
    assert main(["reproduce", "--out", str(out), "--quick", "--no-progress"]) == 0
    return out
