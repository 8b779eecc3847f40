"""Fixtures of the robot tests."""

from __future__ import annotations

import pytest

import adrcarm
from _rbt_util import DATA, ur5_urdf


@pytest.fixture(scope="session")
def jr605():
    return adrcarm.load_robot("jr605")


@pytest.fixture(scope="session")
def ur5():
    p = ur5_urdf()
    if p is None:
        pytest.skip("example-robot-data (UR5 URDF) not installed")
    return adrcarm.load_robot(p, drives=DATA / "ur5.drives.toml")
