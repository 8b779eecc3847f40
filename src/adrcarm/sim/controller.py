"""The contract between the simulator and a controller (see docs/architecture.md, "Order of a tick")."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Task:
    """A periodic discrete update of a controller.

    ``update(k, t, y_motor)`` is called at every tick ``k`` with ``k % (period / dt) == 0``;
    ``y_motor`` is the encoder sample of that tick (motor rad, shape ``(n,)``), an array of its
    own: the task may keep it (e.g. as the previous sample of a difference) or change it.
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


@dataclass(frozen=True)
class CompiledController:
    """What the compiled engine needs of a controller whose tasks are compiled.

    ``params``: a numba-compatible record (namedtuple of arrays and scalars) fixed for the run;
    ``state``: a record of arrays changed in place, with ``state.u`` the command [A] ``(n,)`` and
    ``state.probes`` ``(P, n)`` the probe signals named by ``probe_names``; ``tasks``: tuple of
    ``(name, period, fn)`` with ``fn(params, state, k, y)`` compiled (numba), run in this order;
    ``reset(params, state, y_motor0)`` compiled. A controller offers it through ``compiled()``;
    its ``tasks()`` must call the same functions.
    """

    params: tuple
    state: tuple
    tasks: tuple
    reset: Callable
    probe_names: tuple
