"""Status codes of the per-tick divergence check (the check itself is the plant's compiled
``kernels.check``; the simulator turns a code into :class:`~adrcarm.errors.SimulationDiverged`)."""

from ..plant.kernels import LOST, NONFINITE, OK, TOO_FAST

__all__ = ["OK", "NONFINITE", "TOO_FAST", "LOST"]
