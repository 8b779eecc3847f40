"""Constants and helpers of the robot tests (unique module name: tests/ has no packages)."""

from __future__ import annotations

import glob
import importlib.metadata
import site
from pathlib import Path

import numpy as np

DATA = Path(__file__).parent / "data"
JR605_TOML = Path(__file__).parents[2] / "src" / "adrcarm" / "data" / "jr605.toml"
Q0 = np.array([0.0, -np.pi / 2, 0.0, 0.0, np.pi / 2, 0.0])


def ur5_urdf() -> Path | None:
    """Locate ur5_robot.urdf of the example-robot-data package (None if absent)."""
    try:
        for f in importlib.metadata.files("example-robot-data") or []:
            if str(f).endswith("ur_description/urdf/ur5_robot.urdf"):
                p = Path(f.locate())
                if p.exists():
                    return p
    except importlib.metadata.PackageNotFoundError:
        pass
    for sp in site.getsitepackages():
        hits = glob.glob(f"{sp}/cmeel.prefix/share/example-robot-data/robots/ur_description/"
                         "urdf/ur5_robot.urdf")
        if hits:
            return Path(hits[0])
    return None
