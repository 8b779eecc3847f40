"""Trajectories: speed profiles, Cartesian paths and joint references through IK."""

from .paths import Arc, Circle, Line, Path, PathSequence, circle_through
from .profiles import SpeedProfile
from .joint import COND_MAX, LENGTH_SCALE, joint_reference, joint_waypoints
from .reference import JointReference
from .trajectory import (
    DT_DEFAULT,
    PAPER_A,
    PAPER_B,
    PAPER_C,
    PAPER_CENTRE,
    PAPER_RAMP_TIME,
    CartesianTrajectory,
    Segment,
    arc_trajectory,
    circle_trajectory,
    concatenate,
    line_trajectory,
    paper_circle,
    path_trajectory,
)

__all__ = [
    "COND_MAX", "LENGTH_SCALE", "joint_reference", "joint_waypoints",
    "Arc", "CartesianTrajectory", "Circle", "DT_DEFAULT", "JointReference", "Line", "PAPER_A",
    "PAPER_B", "PAPER_C", "PAPER_CENTRE", "PAPER_RAMP_TIME", "Path", "PathSequence", "Segment",
    "SpeedProfile", "arc_trajectory", "circle_through", "circle_trajectory", "concatenate",
    "line_trajectory", "paper_circle", "path_trajectory",
]
