"""The long fuzz tier runs only when asked for: ``pytest -m fuzz_long tests/fuzz`` (the marker
is registered in pyproject.toml)."""

from __future__ import annotations

import pytest


def pytest_collection_modifyitems(config, items):
    if "fuzz_long" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="long fuzz tier: run with -m fuzz_long")
    for item in items:
        if "fuzz_long" in item.keywords:
            item.add_marker(skip)
