"""adrcarm: ADRC with dynamic feedforward for multi-joint industrial robots."""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import AdrcarmError, ConfigError, KinematicsError, SimulationDiverged, TrajectoryError


def load_robot(name_or_path, **kwargs):
    """Load a robot: ``"jr605"`` (built in), a robot ``.toml`` file, or a ``.urdf`` with drive data."""
    from .robot import load_robot as _load

    return _load(name_or_path, **kwargs)


__all__ = [
    "AdrcarmError",
    "ConfigError",
    "KinematicsError",
    "SimulationDiverged",
    "TrajectoryError",
    "load_robot",
]
