"""Trajectories: speed profiles, Cartesian paths and joint references through IK."""

from .reference import JointReference

__all__ = ["JointReference"]
