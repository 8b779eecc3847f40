"""``adrcarm config``: the documented gains template, and a check of a gains file.

``adrcarm config --template``  prints a commented gains file to start from (every key shown is
commented out at its default value);
``adrcarm config --defaults``  prints the built-in defaults with the reasoning behind each value;
``adrcarm config FILE``  loads FILE for every controller kind, as ``run``/``reproduce --config``
would, and says which values differ from the defaults.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

TEMPLATE = "gains_template.toml"


def template_text() -> str:
    """The gains template shipped in the package (data/gains_template.toml)."""
    return resources.files("adrcarm").joinpath("data", TEMPLATE).read_text(encoding="utf-8")


def add_parser(subparsers) -> None:
    c = subparsers.add_parser("config", help="print a documented gains template, or check a gains file",
                              description="--template prints a commented gains file to copy "
                              "(adrcarm config --template > my_gains.toml); FILE checks a gains file the "
                              "way run/reproduce --config would and lists what it changes.")
    g = c.add_mutually_exclusive_group(required=True)
    g.add_argument("--template", action="store_true", help="print the gains template")
    g.add_argument("--defaults", action="store_true", help="print the built-in defaults with their reasons "
                   "(data/controllers.toml)")
    g.add_argument("file", nargs="?", type=Path, help="a gains TOML to check")


def run(args) -> int:
    if args.template:
        print(template_text(), end="")
        return 0
    if args.defaults:
        from ..control.config import defaults_text

        print(defaults_text(), end="")
        return 0
    from dataclasses import fields

    import numpy as np

    from .._infra.files import check_input_file
    from ..control import kinds, load_controller_config

    check_input_file(args.file, "config", "a gains TOML file (start from: adrcarm config --template)")
    changed = []
    tables = list(kinds.tables())           # the gains tables the controller kinds read
    for kind in tables:
        mine, default = load_controller_config(args.file, kind), load_controller_config(None, kind)
        for f in fields(mine):
            if f.name == "source":
                continue
            a, b = getattr(mine, f.name), getattr(default, f.name)
            same = np.array_equal(np.asarray(a), np.asarray(b)) if not isinstance(a, str) else a == b
            if not same:
                changed.append(f"[{kind}] {f.name} = {np.asarray(a).tolist()} (default {np.asarray(b).tolist()})")
    print(f"{args.file}: valid for {', '.join(tables)}; "
          + (f"{len(changed)} value(s) differ from the defaults:" if changed else "no value differs from the defaults"))
    for line in changed:
        print("  " + line)
    return 0
