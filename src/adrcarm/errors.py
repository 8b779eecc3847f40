"""Exceptions raised by adrcarm.

Every error a user can cause (a wrong robot file, configuration, trajectory or command line) is an
:class:`AdrcarmError` whose message names the file, the key, the value and what would be right. The
command line prints the message alone, without a traceback.
"""

from __future__ import annotations

from typing import Any


class AdrcarmError(Exception):
    """Base class of every error adrcarm raises on purpose."""


class ConfigError(AdrcarmError, ValueError):
    """A robot file, controller configuration or option is wrong.

    The message reads ``"<file>: <key> = <value>: <what would be right>"``.
    """

    def __init__(self, file: Any, key: str, value: Any, expected: str):
        self.file = str(file) if file is not None else "<config>"
        self.key = key
        if getattr(value, "shape", None) == () and hasattr(value, "item"):
            value = value.item()  # a NumPy scalar reads as a plain number
        elif hasattr(value, "tolist"):
            value = value.tolist()
        self.value = value
        self.expected = expected
        try:
            shown = repr(value)
        except RecursionError:  # a value nested thousands deep (a TOML file can hold one)
            import reprlib

            short = reprlib.Repr()
            short.maxlevel = 3
            shown = short.repr(value)
        if len(shown) > 120:
            shown = shown[:117] + "..."
        super().__init__(f"{self.file}: {key} = {shown}: {expected}")


class KinematicsError(AdrcarmError, ValueError):
    """A pose is unreachable, singular, or outside the joint limits."""


class TrajectoryError(AdrcarmError, ValueError):
    """A path leaves the workspace, crosses a singularity or violates a joint limit."""


class SimulationDiverged(AdrcarmError, RuntimeError):
    """A simulation produced NaN or a runaway state; the message names the joint, time and reason.

    ``series``: the :class:`adrcarm.sim.SimResult` of the ticks recorded before it (set by the
    simulator; ``None`` otherwise)."""

    series = None

    def __init__(self, joint: int, time: float, reason: str):
        self.joint = joint
        self.time = time
        self.reason = reason
        super().__init__(f"simulation diverged at t = {time:.6f} s, joint {joint + 1}: {reason}")


class PlausibilityWarning(UserWarning):
    """A robot file holds a value that is unusual for a real arm but possible (a 4 t link, a
    500:1 gear). Silenced by ``accept_unusual = true`` in the file or
    ``load_robot(..., accept_unusual=True)``; the bounds are in :mod:`adrcarm.robot.plausibility`.
    """
