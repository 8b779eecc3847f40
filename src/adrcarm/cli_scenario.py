"""``adrcarm run FILE.toml`` and ``adrcarm show NAME|FILE``: scenario files on the command line.

``run`` takes a paper experiment (fig9 ... circle: the experiment's runs and figure), a shipped
scenario name or a scenario ``.toml`` (every controller of it); ``show`` prints a scenario resolved,
every default written out, so it can be saved, edited and run (docs/scenarios.md).
"""

from __future__ import annotations

from pathlib import Path


def add_parser(subparsers) -> None:
    """Register ``show`` (``run`` is the experiments' parser, which names scenario files too)."""
    from .scenario import shipped_scenarios

    names = ", ".join(shipped_scenarios())
    s = subparsers.add_parser("show", help="print a scenario resolved (every default written out)",
                              description="Print a shipped scenario or a scenario file as TOML with every "
                              "default filled in; save it, edit it and run it with `adrcarm run FILE.toml`. "
                              f"Shipped: {names}.")
    s.add_argument("scenario", metavar="NAME|FILE.toml", help="a shipped scenario name or a scenario file")


def run(args) -> int:
    """``show``, or ``run`` of something that is not a paper experiment (a scenario file or name)."""
    from .scenario import dumps_scenario, load_scenario

    if args.command == "show":
        print(dumps_scenario(load_scenario(args.scenario)), end="")
        return 0
    from .errors import ConfigError
    from .experiments.reproduce import run_file

    for flag in ("controller", "w", "plant", "config", "quick"):
        if getattr(args, flag, None) not in (None, False):
            raise ConfigError(None, f"--{flag}", str(getattr(args, flag)), "only with a paper experiment "
                              "(fig9 ... circle); in a scenario file set it in the file (adrcarm show NAME)")
    scenario = load_scenario(args.experiment)
    print(f"scenario {scenario.name}: {scenario.source}")
    s = run_file(scenario, Path(args.out), workers=args.workers, progress=not args.no_progress)
    for r in s["runs"]:
        if r["status"] != "ok":
            print(f"{r['controller']}: {r['status']}: {r['diagnosis']}")
            continue
        print(f"{r['controller']:10s} max Cartesian error {r['cartesian_max_error_mm']:.4f} mm, RMS "
              f"{r['cartesian_rms_error_mm']:.4f} mm, max joint error {max(r['joint_max_error_rad']):.3g} rad")
    print(f"wrote {', '.join(s['files'])}, summary.json, config.json and runs/ into {args.out}")
    return 0 if all(r["status"] == "ok" for r in s["runs"]) else 1
