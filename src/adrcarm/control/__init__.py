"""Controllers of adrcarm: ADRC primitives, ESOs, cascade / second-order ADRC, PI, feedforward.

Every loop works on the motor side (encoder motor rad, references ``q_m = eta q``); see
docs/controllers.md for the equations, units, interpretations of Table 2 and the tuning procedure.
"""

from __future__ import annotations

from .adrc import CascadeADRC, SecondOrderADRC
from .base import nominal_b0
from .config import ADRC2Config, ADRCConfig, PIConfig, load_controller_config
from .eso import (
    DiscreteESO,
    EulerESO,
    FirstOrderESO,
    LinearESO,
    SecondOrderESO,
    bandwidth_gains,
    euler_error_matrix,
    euler_stable,
)
from .feedforward import feedforward_current
from .pi import CascadePI
from .primitives import TrackingDifferentiator, fal, fhan, fsg

__all__ = [
    "ADRC2Config", "ADRCConfig", "CascadeADRC", "CascadePI", "DiscreteESO", "EulerESO",
    "FirstOrderESO", "LinearESO", "PIConfig", "SecondOrderADRC", "SecondOrderESO",
    "TrackingDifferentiator", "bandwidth_gains", "euler_error_matrix", "euler_stable", "fal",
    "feedforward_current", "fhan", "fsg", "kinds", "load_controller_config", "nominal_b0",
]

from . import kinds  # noqa: E402 -- the registry of kinds, after the controllers it names
