"""The ``adrcarm`` command.

``adrcarm reproduce --out DIR``  every figure and table of the paper, summaries, raw data;
``adrcarm run EXPERIMENT --out DIR``  one experiment (fig9, fig10, fig11, fig12, table3,
robustness, circle) with a chosen controller, speed, plant or gains file;
``adrcarm plot RESULT.npz``  redraw the figures of a saved run;
``adrcarm robot [NAME|FILE]``  check and describe a robot file;
``adrcarm run FILE.toml`` / ``adrcarm show NAME``  scenario files (``adrcarm.cli_scenario``);
``adrcarm study FILE|NAME --out DIR``  Monte Carlo studies and sweeps on Dask (``adrcarm.cli_study``);
``adrcarm config --template``  a documented gains file to start from (``adrcarm.cli_config``);
``adrcarm analyze`` / ``adrcarm tune``  loop margins and Bode plots / tuning from margins (``adrcarm.cli_analysis``).

Every error a user can cause ends in one line on stderr naming the option or file, the key, the
value and what would be right, with exit status 2; Ctrl-C stops with 130 and SIGTERM with 143
(128 + the signal number) within a second or two, workers included, leaving the output folder as
it was (:mod:`adrcarm._infra.process`, :mod:`adrcarm._infra.outdir`).

Adding a subcommand: write ``src/adrcarm/cli_<name>.py`` with ``add_parser(subparsers)`` (adds one
parser to ``subparsers``) and ``run(args) -> int``, and add ``"<name>"`` to :data:`MODULES`. Its
errors get the same one-line treatment as the built-in commands'.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import math
import os
import sys
import warnings
from pathlib import Path

from . import __version__
from ._infra.process import Interrupted, signals_interrupt
from .errors import AdrcarmError, ConfigError, PlausibilityWarning

#: Subcommands that live in their own module ``adrcarm.cli_<name>``; register one by its name here.
MODULES: tuple[str, ...] = ("config", "analysis", "scenario", "study")

#: The longest revolution ``--w`` may ask for [s]: the run is simulated at 5 kHz and recorded.
MAX_REVOLUTION_S = 60.0
W_MAX = 12.0
W_MIN = 2 * math.pi / MAX_REVOLUTION_S
WORKERS_MAX = 64


def one_line(text: str) -> str:
    """A message as one line (a value with a newline in it must not break the line)."""
    return " ".join(str(text).replace("\r", "\n").split("\n")).strip()


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, like every other adrcarm error
        self.exit(2, f"adrcarm: error: {one_line(message)} (see: {self.prog} --help)\n")


# ------------------------------------------------------------------ argument types
def _number(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number; give {what}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number; give {what}")
    return v


def _speed(text: str) -> float:
    what = f"an angular speed in [{W_MIN:.3g}, {W_MAX:g}] rad/s, e.g. 4"
    v = _number(text, what)
    if v <= 0 or v > W_MAX:
        raise argparse.ArgumentTypeError(f"{text!r} rad/s is out of range; give {what}")
    if v < W_MIN:
        raise argparse.ArgumentTypeError(
            f"{text!r} rad/s would take {2 * math.pi / v:.3g} s of simulated time per revolution, more "
            f"than the longest run allowed ({MAX_REVOLUTION_S:g} s); give {what}")
    return v


def _workers(text: str) -> int:
    what = f"a whole number of processes in [1, {WORKERS_MAX}]"
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number; give {what}") from None
    if not 1 <= v <= WORKERS_MAX:
        raise argparse.ArgumentTypeError(f"{text!r} is out of range; give {what}")
    return v


def _path(text: str) -> Path:
    if text == "":
        raise argparse.ArgumentTypeError("'' is an empty path; give a folder or file name "
                                         "(write . for the current folder)")
    if "\0" in text:
        raise argparse.ArgumentTypeError(f"{text!r} contains a NUL character; give a path without one")
    return Path(text)


def _show(path) -> str:
    """A path as text that any terminal encoding can print."""
    return os.fspath(path).encode("utf-8", "backslashreplace").decode("utf-8")


# ------------------------------------------------------------------ the built-in commands
def _add_reproduce(sub) -> None:
    r = sub.add_parser("reproduce", help="run every experiment of the paper and write figures and summaries",
                       description="Run Figs. 9-12, Table 3 and the robustness study on the paper and ideal "
                       "plants; write PNG/SVG figures, summary.md (ours beside the paper's), summary.json, "
                       "the raw time series (runs/*.npz) and config.json into --out. The files of the "
                       "previous run in --out are replaced as a set; other files there are left alone.")
    r.add_argument("--out", type=_path, default=Path("out"),
                   help="output folder (default: out; created; locked while the run writes it)")
    r.add_argument("--quick", action="store_true",
                   help="short runs that check the pipeline (w = 2 and 8 rad/s, 3 repeatability cycles; "
                   "not the paper's numbers)")
    r.add_argument("--config", type=_path, help="gains TOML overriding the defaults ([adrc], [pi] tables; "
                   "start from: adrcarm config --template)")
    r.add_argument("--workers", type=_workers, default=2, help="processes to run scenarios in (default 2)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")


def _run_reproduce(args) -> int:
    from .experiments import reproduce

    _check_config(args.config)
    s = reproduce(args.out, quick=args.quick, workers=args.workers,
                  controller_config=str(args.config) if args.config else None,
                  progress=not args.no_progress)
    print(f"wrote {len(s['files'])} figure files, summary.md, summary.json, config.json and the "
          f"runs/ of every simulation into {_show(args.out)} in {s['wall_time_s']:.1f} s")
    return 0


def _add_run(sub) -> None:
    from .experiments import CONTROLLERS, EXPERIMENTS, PLANTS
    from .experiments.paper import Plan

    w_full, w_quick = Plan().w_main, Plan(quick=True).w_main
    u = sub.add_parser("run", help="run one experiment", description="Run one experiment and write its figure, "
                       "summary.json, config.json and the raw time series (NPZ and CSV) into --out.")
    u.add_argument("experiment", metavar="EXPERIMENT|SCENARIO", type=_nonempty_scenario,
                   help=f"an experiment ({', '.join(EXPERIMENTS)}), a shipped scenario or a scenario .toml")
    u.add_argument("--controller", choices=CONTROLLERS, help="controller (default: the experiment's own)")
    u.add_argument("--w", type=_speed, help=f"angular speed about the circle centre [rad/s], in "
                   f"[{W_MIN:.3g}, {W_MAX:g}] (default {w_full:g}; {w_quick:g} with --quick; fig12 without "
                   "--w sweeps the paper's speeds)")
    u.add_argument("--plant", choices=PLANTS, help="plant preset (default paper)")
    u.add_argument("--config", type=_path, help="gains TOML overriding the defaults "
                   "(start from: adrcarm config --template)")
    u.add_argument("--out", required=True, type=_path, help="output folder (created; locked while the run "
                   "writes it)")
    u.add_argument("--quick", action="store_true", help=f"shorter runs (default speed {w_quick:g} rad/s)")
    u.add_argument("--workers", type=_workers, default=2, help="processes (default 2)")
    u.add_argument("--no-progress", action="store_true", help="no progress bar")


def _nonempty_scenario(text: str) -> str:
    if text.strip() == "" or "\0" in text:
        raise argparse.ArgumentTypeError(f"{text!r}: an experiment, a shipped scenario or a scenario .toml")
    return text


def _run_run(args) -> int:
    from .experiments import EXPERIMENTS, run_one

    if args.experiment not in EXPERIMENTS:          # a scenario name or file (adrcarm.cli_scenario)
        from . import cli_scenario
        from ._infra.files import check_input_file

        if args.experiment.endswith(".toml") or os.path.lexists(args.experiment):
            check_input_file(args.experiment, "scenario", "a scenario .toml file (see: adrcarm show circle)")
        return cli_scenario.run(args)
    _check_config(args.config)
    s = run_one(args.experiment, args.out, controller=args.controller, w=args.w, plant=args.plant,
                controller_config=str(args.config) if args.config else None, quick=args.quick,
                workers=args.workers, progress=not args.no_progress)
    for m in s["runs"]:
        print(f"{m['plant']:6s} {m['controller']:6s} w = {m['w']:g} rad/s: max Cartesian error "
              f"{m['cartesian_max_error_mm']:.4f} mm, RMS {m['cartesian_rms_error_mm']:.4f} mm")
    print(f"scenario file: {', '.join(s['scenario_files'])}")
    print(f"wrote {', '.join(s['files'])} and the run data into {_show(args.out)}")
    return 0


def _add_plot(sub) -> None:
    pl = sub.add_parser("plot", help="redraw the figures of a saved run (runs/*.npz)",
                        description="Redraw joint tracking, the Cartesian error along the path and the error "
                        "against time of a result file written by adrcarm run/reproduce.")
    pl.add_argument("result", type=_path, help="a .npz result file")
    pl.add_argument("--out", type=_path, help="output folder (default: beside the result file; created)")


def _run_plot(args) -> int:
    from ._infra.files import check_input_file
    from ._infra.outdir import check_folder
    from .replot import replot

    check_input_file(args.result, "result", "a .npz result file written by adrcarm")
    out = args.out if args.out is not None else (args.result.parent if str(args.result.parent) else Path("."))
    check_folder(out, "--out")  # created by replot only once the result file has passed its checks
    files = replot(args.result, out)
    print("wrote " + ", ".join(_show(f) for f in files))
    return 0


def _add_robot(sub) -> None:
    rb = sub.add_parser("robot", help="load a robot file and describe it",
                        description="Load a built-in robot, a robot TOML or a URDF (with its drives TOML) "
                        "and print its kinematics and drive data; a wrong file stops with a clear message.")
    rb.add_argument("robot", nargs="?", default="jr605", type=_nonempty, help="jr605 (default), a .toml or a .urdf")
    rb.add_argument("--drives", type=_path, help="drive TOML of a URDF (default: <stem>.drives.toml beside it)")


def _nonempty(text: str) -> str:
    if text.strip() == "":
        raise argparse.ArgumentTypeError(f"{text!r} is empty; give jr605, a robot .toml or a .urdf")
    if "\0" in text:
        raise argparse.ArgumentTypeError(f"{text!r} contains a NUL character")
    return text


def _run_robot(args) -> int:
    from ._infra.files import check_input_file
    from .robot import builtin_robots, load_robot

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


def _check_config(path) -> None:
    if path is not None:
        from ._infra.files import check_input_file

        check_input_file(path, "--config", "a gains TOML file (start from: adrcarm config --template)")


_BUILTIN = (("reproduce", _add_reproduce, _run_reproduce), ("run", _add_run, _run_run),
            ("plot", _add_plot, _run_plot), ("robot", _add_robot, _run_robot))


def build_parser() -> argparse.ArgumentParser:
    """The parser; ``parser.adrcarm_commands`` maps each subcommand to its ``run(args)``."""
    p = _Parser(prog="adrcarm", description="ADRC with dynamic feedforward for multi-joint industrial robots: "
                "simulate the HSR-JR605 (or any robot file), compare cascade ADRC with the PI baseline, and "
                "reproduce Cheng et al.'s figures and tables.")
    p.add_argument("--version", action="version", version=f"adrcarm {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    commands = {}
    for name, add, run in _BUILTIN:
        add(sub)
        commands[name] = run
    for mod_name in MODULES:
        mod = importlib.import_module(f".cli_{mod_name}", __package__)
        before = set(sub.choices)
        mod.add_parser(sub)
        for name in set(sub.choices) - before:
            commands[name] = mod.run
    p.adrcarm_commands = commands
    return p


def _error_line(exc: BaseException) -> str:
    if isinstance(exc, ConfigError) and exc.file == "<config>":  # a command-line option, not a file
        shown = repr(exc.value)
        shown = shown if len(shown) <= 120 else shown[:117] + "..."
        return f"{exc.key} = {shown}: {exc.expected}"
    return str(exc)


def _warning_line(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning of adrcarm's own (e.g. PlausibilityWarning) as one line on stderr."""
    if issubclass(category, PlausibilityWarning):
        print(f"adrcarm: warning: {one_line(str(message))}", file=sys.stderr if file is None else file)
    else:
        _show_warning(message, category, filename, lineno, file, line)


def main(argv=None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    with signals_interrupt(), _one_line_warnings():
        try:
            parser = build_parser()
            try:
                args = parser.parse_args(argv)
            except SystemExit as exc:  # --help, --version, or a bad command line (already reported)
                return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
            return int(parser.adrcarm_commands[args.command](args) or 0)
        except Interrupted as exc:
            print(f"adrcarm: stopped by {exc}; output folders are left as they were", file=sys.stderr)
            return exc.exit_status
        except KeyboardInterrupt:
            print("adrcarm: interrupted; output folders are left as they were", file=sys.stderr)
            return 130
        except AdrcarmError as exc:
            print(f"adrcarm: error: {one_line(_error_line(exc))}", file=sys.stderr)
            return 2
        except OSError as exc:  # the file system refused something the checks could not foresee
            where = f"{_show(exc.filename)}: " if exc.filename else ""
            print(f"adrcarm: error: {where}{one_line(exc.strerror or exc)}", file=sys.stderr)
            return 2


@contextlib.contextmanager
def _one_line_warnings():
    global _show_warning
    _show_warning = warnings.showwarning
    warnings.showwarning = _warning_line
    try:
        yield
    finally:
        warnings.showwarning = _show_warning


_show_warning = warnings.showwarning


def entry() -> None:
    """The ``adrcarm`` console command: :func:`main`, then exit with its status. A run stopped by
    a signal leaves at once with ``os._exit`` (its cleanup is done), so a second signal arriving
    while the interpreter would shut down cannot kill it by the signal or find it hanging."""
    try:
        status = main()
    except KeyboardInterrupt:          # a second Ctrl-C between the cleanup and the exit
        status = 130
    if status in (130, 143):
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(status)
    sys.exit(status)


def _describe(robot) -> str:
    import numpy as np

    T = robot.fk(robot.q_home)
    d = robot.drives
    lines = [f"{robot.name}: {robot.n} joints, from {_show(robot.source)}",
             f"tool at q_home: ({', '.join(f'{x * 1e3:.1f}' for x in T[:3, 3])}) mm",
             f"gravity at q_home [N m]: {np.array2string(robot.gravity(robot.q_home), precision=2)}",
             f"gear ratio: {d.eta.tolist()}", f"k_m [N m/A]: {d.k_m.tolist()}",
             f"rotor inertia [kg m^2]: {d.J_m.tolist()}",
             f"gear stiffness [N m/rad]: {d.gear_stiffness.tolist()}"]
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
