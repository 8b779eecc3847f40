"""Multi-rate scheduler, simulator (compiled and Python engines) and result container."""

from .controller import CompiledController, Controller, Task
from .result import SimResult
from .simple import JointPD
from .simulator import SimOptions, batch_key, simulate, simulate_batch, ticks_per_period

__all__ = ["CompiledController", "Controller", "JointPD", "SimOptions", "SimResult", "Task",
           "batch_key", "simulate", "simulate_batch", "ticks_per_period"]
