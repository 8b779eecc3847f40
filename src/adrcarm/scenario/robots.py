"""The per-process robot cache: a scenario names its robot, and each process builds it once.

Runs sent to worker processes carry a :class:`~adrcarm.scenario.model.RobotRef` (a name or file
paths), never a Pinocchio model; the worker loads the robot here the first time it needs it.
"""

from __future__ import annotations

from functools import lru_cache

from ..robot import load_robot


@lru_cache(maxsize=16)
def robot(ref):
    """The robot a :class:`~adrcarm.scenario.model.RobotRef` names (loaded once per process)."""
    if ref.name is not None:
        return load_robot(ref.name)
    return load_robot(ref.file, **({"drives": ref.drives} if ref.drives else {}))


def builtin(name: str):
    """A built-in robot by name, from the same cache."""
    from .model import RobotRef

    return robot(RobotRef(name=name))
