"""``adrcarm robot``: check a robot file and describe it."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import ConfigError
from . import _args as A


def add_parser(sub) -> None:
    rb = sub.add_parser("robot", help="load a robot file and describe it",
                        description="Load a built-in robot, a robot TOML or a URDF (with its drives TOML) "
                        "and print its kinematics and drive data; a wrong file stops with a clear message.")
    rb.add_argument("robot", nargs="?", default="jr605", type=A.nonempty, help="jr605 (default), a .toml or a .urdf")
    rb.add_argument("--drives", type=A.path, help="drive TOML of a URDF (default: <stem>.drives.toml beside it)")


def run(args) -> int:
    from .._infra.files import check_input_file
    from ..robot import builtin_robots, load_robot

    name = args.robot
    if name not in builtin_robots() and os.path.lexists(name):
        check_input_file(name, "robot", "a robot .toml or .urdf file")
    if args.drives is not None:
        if Path(name).suffix.lower() != ".urdf":
            raise ConfigError(None, "--drives", str(args.drives),
                              f"only with a .urdf robot (a {name!r} robot carries its drives itself); drop --drives")
        check_input_file(args.drives, "--drives", "a drive TOML file")
    robot = load_robot(str(name), **({"drives": str(args.drives)} if args.drives else {}))
    print(_describe(robot))
    return 0


def _describe(robot) -> str:
    import numpy as np

    T = robot.fk(robot.q_home)
    d = robot.drives
    lines = [f"{robot.name}: {robot.n} joints, from {A.show(robot.source)}",
             f"tool at q_home: ({', '.join(f'{x * 1e3:.1f}' for x in T[:3, 3])}) mm",
             f"gravity at q_home [N m]: {np.array2string(robot.gravity(robot.q_home), precision=2)}",
             f"gear ratio: {d.eta.tolist()}", f"k_m [N m/A]: {d.k_m.tolist()}",
             f"rotor inertia [kg m^2]: {d.J_m.tolist()}",
             f"gear stiffness [N m/rad]: {d.gear_stiffness.tolist()}"]
    return "\n".join(lines)
