"""The ``adrcarm`` command.

``adrcarm reproduce --out DIR``  every figure and table of the paper, summaries, raw data;
``adrcarm run EXPERIMENT --out DIR``  one experiment (fig9, fig10, fig11, fig12, table3,
robustness, circle) with a chosen controller, speed, plant or gains file;
``adrcarm plot RESULT.npz``  redraw the figures of a saved run;
``adrcarm robot [NAME|FILE]``  check and describe a robot file.

Errors a user can cause print one line naming the file, key, value and fix, and exit with 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import cli_scenario
from . import cli_study
from .errors import AdrcarmError
from .experiments.paper import EXPERIMENTS


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, like every other adrcarm error
        self.print_usage(sys.stderr)
        self.exit(2, f"adrcarm: error: {message}\n")


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--w = {text!r}: an angular speed in rad/s, e.g. 4") from None
    if not (0 < v <= 12):
        raise argparse.ArgumentTypeError(f"--w = {text}: an angular speed in (0, 12] rad/s")
    return v


def _workers(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--workers = {text!r}: a whole number >= 1") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"--workers = {text}: a whole number >= 1")
    return v


def build_parser() -> argparse.ArgumentParser:
    from .experiments import CONTROLLERS, EXPERIMENTS, PLANTS

    p = _Parser(prog="adrcarm", description="ADRC with dynamic feedforward for multi-joint industrial robots: "
                "simulate the HSR-JR605 (or any robot file), compare cascade ADRC with the PI baseline, and "
                "reproduce Cheng et al.'s figures and tables.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    r = sub.add_parser("reproduce", help="run every experiment of the paper and write figures and summaries",
                       description="Run Figs. 9-12, Table 3 and the robustness study on the paper and ideal "
                       "plants; write PNG/SVG figures, summary.md (ours beside the paper's), summary.json, "
                       "the raw time series (runs/*.npz) and config.json into --out.")
    r.add_argument("--out", type=Path, default=Path("out"),
                   help="output folder (default: out; created; files of the same name inside are replaced)")
    r.add_argument("--quick", action="store_true", help="short runs that check the pipeline (not the paper's numbers)")
    r.add_argument("--config", type=Path, help="controller TOML overriding the default gains ([adrc], [pi] tables)")
    r.add_argument("--workers", type=_workers, default=2, help="processes to run scenarios in (default 2)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")

    u = sub.add_parser("run", help="run one experiment or scenario file", description="Run one experiment of the "
                       "paper, or every controller of a scenario file (docs/scenarios.md), and write its figures, "
                       "summary.json, config.json and the raw time series (NPZ and CSV) into --out.")
    u.add_argument("experiment", metavar="EXPERIMENT|SCENARIO",
                   help=f"an experiment ({', '.join(EXPERIMENTS)}), a shipped scenario or a scenario .toml")
    u.add_argument("--controller", choices=CONTROLLERS, help="controller (default: the experiment's own)")
    u.add_argument("--w", type=_positive_float, help="angular speed about the circle centre [rad/s] (default 2)")
    u.add_argument("--plant", choices=PLANTS, help="plant preset (default paper)")
    u.add_argument("--config", type=Path, help="controller TOML overriding the default gains")
    u.add_argument("--out", required=True, type=Path, help="output folder")
    u.add_argument("--quick", action="store_true", help="shorter runs")
    u.add_argument("--workers", type=_workers, default=2, help="processes (default 2)")
    u.add_argument("--no-progress", action="store_true", help="no progress bar")

    pl = sub.add_parser("plot", help="redraw the figures of a saved run (runs/*.npz)",
                        description="Redraw joint tracking and the Cartesian path of a result file written by "
                        "adrcarm run/reproduce.")
    pl.add_argument("result", type=Path, help="a .npz result file")
    pl.add_argument("--out", type=Path, help="output folder (default: beside the result file)")

    rb = sub.add_parser("robot", help="load a robot file and describe it",
                        description="Load a built-in robot, a robot TOML or a URDF (with its drives TOML) "
                        "and print its kinematics and drive data; a wrong file stops with a clear message.")
    rb.add_argument("robot", nargs="?", default="jr605", help="jr605 (default), a .toml or a .urdf")
    rb.add_argument("--drives", type=Path, help="drive TOML of a URDF")
    cli_scenario.add_parser(sub)
    cli_study.add_parser(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "reproduce":
            from .experiments import reproduce

            s = reproduce(args.out, quick=args.quick, workers=args.workers,
                          controller_config=str(args.config) if args.config else None,
                          progress=not args.no_progress)
            print(f"wrote {len(s['files'])} figure files, summary.md, summary.json, config.json and the "
                  f"runs/ of every simulation into {args.out} in {s['wall_time_s']:.1f} s")
        elif args.command == "study":
            return cli_study.run(args)
        elif args.command == "show" or (args.command == "run" and args.experiment not in EXPERIMENTS):
            return cli_scenario.run(args)
        elif args.command == "run":
            from .experiments import run_one

            s = run_one(args.experiment, args.out, controller=args.controller, w=args.w, plant=args.plant,
                        controller_config=str(args.config) if args.config else None, quick=args.quick,
                        workers=args.workers, progress=not args.no_progress)
            for m in s["runs"]:
                print(f"{m['plant']:6s} {m['controller']:6s} w = {m['w']:g} rad/s: max Cartesian error "
                      f"{m['cartesian_max_error_mm']:.4f} mm, RMS {m['cartesian_rms_error_mm']:.4f} mm")
            print(f"scenario file: {', '.join(s['scenario_files'])}")
            print(f"wrote {', '.join(s['files'])} and the run data into {args.out}")
        elif args.command == "plot":
            from .replot import replot

            files = replot(args.result, args.out)
            print("wrote " + ", ".join(str(f) for f in files))
        elif args.command == "robot":
            from .robot import load_robot

            robot = load_robot(str(args.robot), **({"drives": str(args.drives)} if args.drives else {}))
            print(_describe(robot))
    except AdrcarmError as exc:
        print(f"adrcarm: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("adrcarm: interrupted; nothing was written", file=sys.stderr)
        return 130
    return 0


def _describe(robot) -> str:
    import numpy as np

    T = robot.fk(robot.q_home)
    d = robot.drives
    lines = [f"{robot.name}: {robot.n} joints, from {robot.source}",
             f"tool at q_home: ({', '.join(f'{x * 1e3:.1f}' for x in T[:3, 3])}) mm",
             f"gravity at q_home [N m]: {np.array2string(robot.gravity(robot.q_home), precision=2)}",
             f"gear ratio: {d.eta.tolist()}", f"k_m [N m/A]: {d.k_m.tolist()}",
             f"rotor inertia [kg m^2]: {d.J_m.tolist()}",
             f"gear stiffness [N m/rad]: {d.gear_stiffness.tolist()}"]
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
