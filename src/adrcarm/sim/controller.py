"""The contract between the simulator and a controller (see docs/architecture.md, "Order of a tick")."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Task:
    """A periodic discrete update of a controller.

    ``update(k, t, y_motor)`` is called at every tick ``k`` with ``k % (period / dt) == 0``;
    ``y_motor`` is the encoder sample of that tick (motor rad, shape ``(n,)``).
    """

    name: str
    period: float
    update: Callable[[int, float, np.ndarray], None]


@runtime_checkable
class Controller(Protocol):
    """What the simulator needs of a controller. Tasks due in one tick run in list order."""

    n: int

    def tasks(self) -> list[Task]: ...

    def reset(self, y_motor0: np.ndarray) -> None: ...

    @property
    def command(self) -> np.ndarray: ...

    def probes(self) -> dict[str, np.ndarray]: ...
