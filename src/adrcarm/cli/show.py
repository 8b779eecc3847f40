"""``adrcarm show NAME|FILE``: a scenario resolved, every default written out, so it can be saved,
edited and run with ``adrcarm run FILE.toml`` (docs/scenarios.md).
"""

from __future__ import annotations


def add_parser(subparsers) -> None:
    from ..scenario.schema import shipped_scenarios

    names = ", ".join(shipped_scenarios())
    s = subparsers.add_parser("show", help="print a scenario resolved (every default written out)",
                              description="Print a shipped scenario or a scenario file as TOML with every "
                              "default filled in; save it, edit it and run it with `adrcarm run FILE.toml`. "
                              f"Shipped: {names}.")
    s.add_argument("scenario", metavar="NAME|FILE.toml", help="a shipped scenario name or a scenario file")


def run(args) -> int:
    """Print the scenario resolved."""
    from ..scenario import dumps_scenario, load_scenario

    print(dumps_scenario(load_scenario(args.scenario)), end="")
    return 0
