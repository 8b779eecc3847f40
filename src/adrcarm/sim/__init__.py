"""Multi-rate scheduler, simulator and result container."""

from .controller import Controller, Task
from .result import SimResult
from .simple import JointPD
from .simulator import SimOptions, simulate, ticks_per_period

__all__ = ["Controller", "JointPD", "SimOptions", "SimResult", "Task", "simulate", "ticks_per_period"]
