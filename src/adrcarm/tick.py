"""The simulator tick: the one definition every package imports.

``TICK`` [s] is the period of the simulator's clock and of the paper's velocity loop (Table 2:
h2 = 200 us, 5 kHz); every other period is a whole multiple of it. This module imports nothing,
so the trajectory and simulator packages can use it without reaching into ``adrcarm.control``
(which imports them).
"""

from __future__ import annotations

#: the simulator tick [s] (Table 2's h2)
TICK: float = 2e-4

__all__ = ["TICK"]
