"""Load a robot by name or file: the built-in robots, a robot TOML (:mod:`.toml_format`) or a
URDF with its drive TOML (:mod:`.urdf_format`). The formats are documented in
``docs/robot-files.md``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from .._infra.schema import did_you_mean
from ..errors import ConfigError
from .._infra.toml import check_regular_file, read_toml
from .robot import Robot
from .toml_format import load_robot_toml
from .urdf_format import example_robot_data_file, load_builtin_urdf, load_urdf

__all__ = ["load_robot", "builtin_robots", "read_toml", "example_robot_data_file"]


def builtin_robots() -> dict:
    """Names and paths of the built-in robot files: ``jr605``, ``data/robots/*.toml``, and the
    URDF robots whose ``data/robots/<name>.drives.toml`` names a URDF (``urdf = "..."``)."""
    data = resources.files("adrcarm") / "data"
    out = {}
    jr = data / "jr605.toml"
    if jr.is_file():
        out["jr605"] = Path(str(jr))
    robots = data / "robots"
    if robots.is_dir():
        for f in robots.iterdir():
            if f.name.endswith(".toml"):
                out[f.name[:-len(".drives.toml")] if f.name.endswith(".drives.toml") else f.name[:-5]] = Path(str(f))
    return out


def load_robot(name_or_path, *, drives=None, accept_unusual: bool = False) -> Robot:
    """Load a robot.

    Parameters
    ----------
    name_or_path : str or path-like
        ``"jr605"`` (built in), a robot ``.toml`` file, or a ``.urdf`` file.
    drives : str or path-like, optional
        Drive TOML of a URDF robot (default: ``<stem>.drives.toml`` beside the URDF). Refused
        for a TOML or built-in robot, whose drive data is in the robot file itself.
    accept_unusual : bool
        Load values outside the *soft* plausibility band (unusual for a real arm but possible)
        without a :class:`~adrcarm.errors.PlausibilityWarning`; the same as
        ``accept_unusual = true`` in the file. Values outside the hard band are always refused
        (:mod:`adrcarm.robot.plausibility`, docs/robot-files.md).

    Returns
    -------
    Robot

    Raises
    ------
    ConfigError
        Unknown name, missing or unreadable file, a file that is not a regular file (FIFO,
        device), anything wrong or physically implausible in the files.
    """
    if not isinstance(name_or_path, (str, Path)) or isinstance(name_or_path, bool):
        import os

        if not isinstance(name_or_path, os.PathLike):
            raise ConfigError("<load_robot>", "name_or_path", repr(name_or_path),
                              "a built-in robot name (e.g. 'jr605') or a .toml/.urdf path")
    if not isinstance(accept_unusual, bool):
        raise ConfigError("<load_robot>", "accept_unusual", repr(accept_unusual), "True or False")
    s = str(name_or_path)
    p = Path(s)
    if p.suffix.lower() == ".urdf":
        return load_urdf(p, drives, accept_unusual)
    if drives is not None:
        raise ConfigError(s, "drives", str(drives),
                          "no drive file: a TOML robot carries its drive data in its own "
                          "[drives] table; drives= (--drives) is for a URDF robot only")
    if p.suffix.lower() == ".toml":
        check_regular_file(p, "robot file")
        return load_robot_toml(p, accept_unusual)
    known = builtin_robots()
    if s in known:
        if known[s].name.endswith(".drives.toml"):
            return load_builtin_urdf(known[s], accept_unusual)
        return load_robot_toml(known[s], accept_unusual)
    hint = did_you_mean(s, sorted(known))
    raise ConfigError("<built-in robots>", "name", s,
                      f"unknown robot; {hint}built-in: {', '.join(sorted(known))}; or give a "
                      ".toml or .urdf path")
