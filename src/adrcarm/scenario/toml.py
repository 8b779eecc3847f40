"""The resolved scenario as TOML (``adrcarm show``), and loading a scenario in one call."""

from __future__ import annotations

import re

import tomli_w

from .spec import Scenario, resolve
from .schema import load_scenario_dict


def load_scenario(name_or_path) -> Scenario:
    """``resolve(*load_scenario_dict(name_or_path))``."""
    d, source = load_scenario_dict(name_or_path)
    return resolve(d, source)


def dumps_scenario(s: Scenario) -> str:
    """The resolved scenario as a TOML file that resolves to the same runs (same run keys)."""
    head = (f"# adrcarm scenario, resolved from {s.source}: every default written out.\n"
            f"# Copy, edit and run it with: adrcarm run FILE.toml --out DIR (docs/scenarios.md)\n")
    if s.duration is None:
        head += "# duration: not set, so the run ends with the path\n"
    return head + "\n" + _compact(tomli_w.dumps(s.to_dict()))


_SCALARS = re.compile(r"\[\n((?:\s*[^\[\]\n{}]+,\n)+)\s*\]")


def _compact(text: str) -> str:
    """Arrays of numbers on one line (tomli_w writes one element per line); the TOML is unchanged."""
    def one_line(m):
        items = [x.strip().rstrip(",") for x in m.group(1).strip().splitlines()]
        return "[" + ", ".join(items) + "]"

    for _ in range(3):  # inner arrays first, then the arrays of arrays they leave
        text = _SCALARS.sub(one_line, text)
    return text
