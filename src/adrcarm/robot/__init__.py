"""Robot descriptions, Pinocchio model, kinematics (FK, Jacobian, IK) and dynamics.

``load_robot("jr605")`` returns a :class:`Robot`; see ``docs/architecture.md`` and
``docs/robot-files.md``.
"""

from __future__ import annotations

from .description import DHJoint, Drives, Friction, KinematicDescription, LinkInertia, Payload
from .loader import builtin_robots, load_robot
from .robot import Robot

__all__ = ["DHJoint", "Drives", "Friction", "KinematicDescription", "LinkInertia", "Payload",
           "Robot", "builtin_robots", "load_robot"]
