"""What the controller drives: current loop, gear, rigid or elastic joints, friction, encoders."""

from . import kernels, loads
from .plant import Plant, PlantConfig, SensorConfig

__all__ = ["Plant", "PlantConfig", "SensorConfig", "kernels", "loads"]
