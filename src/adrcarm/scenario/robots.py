"""Which robot a scenario names, and the per-process robot cache: each process builds it once.

Runs sent to worker processes carry a :class:`RobotRef` (a name or file
paths), never a Pinocchio model; the worker loads the robot here the first time it needs it.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ..robot import load_robot


@dataclass(frozen=True)
class RobotRef:
    """Which robot: a built-in ``name``, or a robot TOML / URDF ``file`` (with ``drives``)."""

    name: str | None = None
    file: str | None = None
    drives: str | None = None

    def load(self):
        """The robot, from the per-process cache (:func:`robot`)."""
        return robot(self)

    def label(self) -> str:
        return self.name or Path(self.file).stem

    def to_dict(self) -> dict:
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}

    def identity(self) -> dict:
        """What the run key sees: the name, or the files' contents (a moved file keeps its key)."""
        if self.name is not None:
            return {"name": self.name}
        out = {"file_sha256": _sha_file(self.file)}
        if self.drives is not None:
            out["drives_sha256"] = _sha_file(self.drives)
        return out


def _sha_file(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@lru_cache(maxsize=16)
def robot(ref):
    """The robot a :class:`RobotRef` names (loaded once per process)."""
    if ref.name is not None:
        return load_robot(ref.name)
    return load_robot(ref.file, **({"drives": ref.drives} if ref.drives else {}))


def builtin(name: str):
    """A built-in robot by name, from the same cache."""
    return robot(RobotRef(name=name))
