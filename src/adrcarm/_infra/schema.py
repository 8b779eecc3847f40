"""The schema toolkit every file adrcarm reads is checked with (robot TOML, URDF drive files,
controller gains, scenarios, studies, saved runs).

A mistake becomes one :class:`~adrcarm.errors.ConfigError` naming the file, the (dotted) key, the
value and what would be right. A misspelt name gets the one did-you-mean rule, :func:`closest`:
the known name most like it, compared without regard to case, if :func:`difflib.SequenceMatcher`
rates them at least :data:`CUTOFF` alike.

Leaf checks: :func:`number` (one finite number, optionally ``"inf"``), :func:`scalar` and
:func:`numbers` (a key of a table: one number, or a list of ``n``; defaults, sign, unit scale),
:class:`Leaf` with :func:`check_leaf` (a typed, ranged value of a declared schema). Tables:
:func:`check_table` (a table, no unknown key, every required key), :func:`unknown_key` (the error
for one unknown key).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any, Iterable


from ..errors import ConfigError

__all__ = ["CUTOFF", "closest", "did_you_mean", "dotted", "unknown_key", "check_table", "number",
           "scalar", "numbers", "Leaf", "check_leaf", "range_text", "in_range"]

#: how alike (difflib's ratio, 0..1) a misspelt name and a known one must be for a hint. 0.6 is
#: difflib's own default: a swapped or missing letter in a name of four or more letters passes
#: ("jr650" -> "jr605" 0.8, "ur6" -> "ur5" 0.67, "paylaod" -> "payload" 0.86), while two short
#: names that share a letter or two ("pi" and "ur5": 0.4) do not, which lower cutoffs let through.
CUTOFF = 0.6


def closest(word: Any, known: Iterable) -> str | None:
    """The known name most like ``word`` (case aside) if at least :data:`CUTOFF` alike, else None."""
    names = [str(k) for k in known]
    by_lower = {}
    for k in names:
        by_lower.setdefault(k.lower(), k)
    close = difflib.get_close_matches(str(word).lower(), list(by_lower), n=1, cutoff=CUTOFF)
    return by_lower[close[0]] if close else None


def did_you_mean(word: Any, known: Iterable, prefix: str = "") -> str:
    """``"did you mean 'NAME'? "`` for the :func:`closest` known name (``prefix.NAME`` with a
    prefix), or ``""``: the hint every unknown-name message of adrcarm carries."""
    c = closest(word, known)
    return f"did you mean '{dotted(prefix, c)}'? " if c is not None else ""


def dotted(prefix: str, key: str) -> str:
    """``prefix.key``, or ``key`` at the top of a file."""
    return f"{prefix}.{key}" if prefix else key


def unknown_key(file, prefix: str, key: str, value, known, *, listing: str = "known here",
                qualify: bool = True) -> ConfigError:
    """The error for ``key`` of the table at ``prefix``, which is not one of ``known``:
    ``unknown key; did you mean '...'? <listing>: a, b, c``. ``qualify``: the hint names the
    dotted key (``plant.friction_scale``) rather than the bare one."""
    known = list(known)
    hint = did_you_mean(key, known, prefix if qualify else "")
    return ConfigError(file, dotted(prefix, key), value, f"unknown key; {hint}{listing}: {', '.join(map(str, known))}")


def check_table(file, table, path: str, allowed, required=(), *, listing: str = "valid keys here",
                not_table: str = "expected a table ([...] section)",
                missing: str = "missing required key; add it (see docs/robot-files.md)") -> None:
    """``table`` is a dict whose keys are all in ``allowed`` (listed sorted) and that holds every
    ``required`` key; ``path`` is its dotted name (``""``: the whole file)."""
    if not isinstance(table, dict):
        raise ConfigError(file, path or "<file>", table, not_table)
    for key in table:
        if key not in allowed:
            raise unknown_key(file, path, key, table[key], sorted(allowed), listing=listing, qualify=False)
    for key in sorted(required):
        if key not in table:
            raise ConfigError(file, dotted(path, key), None, missing)


def number(file, key: str, value, what: str = "a number", *, allow_inf: bool = False,
           nonfinite: str | None = None) -> float:
    """``value`` as a float: a number (not a bool), finite, or ``inf`` (also the string ``"inf"``,
    which TOML writes ``inf``) with ``allow_inf``. ``what``: the message for a value that is no
    number; ``nonfinite``: for one that is not finite (default ``what (finite)``)."""
    if isinstance(value, str) and allow_inf and value.strip().lower() in ("inf", "+inf", "infinity"):
        return math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(file, key, value, what)
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise ConfigError(file, key, value, nonfinite if nonfinite is not None else f"{what} (finite)")
    return v


def _robot_number(file, key, value, allow_inf=False):
    return number(file, key, value, "expected a number" + (' (or "inf")' if allow_inf else ""),
                  allow_inf=allow_inf, nonfinite="expected a finite number")


def numbers(file, table: dict, key: str, path: str, n: int, *, default=None, allow_inf=False,
            positive=False, nonneg=False, scale=1.0) -> np.ndarray:
    """``table[key]``: a list of ``n`` numbers (one per joint, or per component when ``n == 3``),
    times ``scale``; ``default`` (broadcast to ``n``) when the key is absent, else required."""
    import numpy as np
    full = dotted(path, key)
    if key not in table:
        if default is None:
            raise ConfigError(file, full, None, f"missing required key; give {n} numbers")
        return np.broadcast_to(np.asarray(default, dtype=float), (n,)).copy()
    value = table[key]
    if not isinstance(value, list):
        raise ConfigError(file, full, value, f"expected an array of {n} numbers")
    if len(value) != n:
        raise ConfigError(file, full, value, f"expected an array of {n} numbers (one per "
                          f"{'component' if n == 3 else 'joint'}), got {len(value)}")
    out = np.array([_robot_number(file, f"{full}[{i}]", v, allow_inf) for i, v in enumerate(value)])
    for i, v in enumerate(out):
        if positive and not v > 0:
            raise ConfigError(file, f"{full}[{i}]", value[i], "must be > 0")
        if nonneg and v < 0:
            raise ConfigError(file, f"{full}[{i}]", value[i], "must be >= 0")
    return out * scale


def scalar(file, table: dict, key: str, path: str, *, default=None, positive=False, nonneg=False,
           scale=1.0) -> float:
    """``table[key]``: one finite number times ``scale``; ``default`` when absent, else required."""
    full = dotted(path, key)
    if key not in table:
        if default is None:
            raise ConfigError(file, full, None, "missing required key; give a number")
        return float(default)
    v = _robot_number(file, full, table[key])
    if positive and not v > 0:
        raise ConfigError(file, full, table[key], "must be > 0")
    if nonneg and v < 0:
        raise ConfigError(file, full, table[key], "must be >= 0")
    return v * scale


# ---------------------------------------------------------------------- declared leaves
@dataclass(frozen=True)
class Leaf:
    """One value of a declared schema: its type, range and meaning (docs tables are built from these)."""

    kind: str            # "str", "bool", "int", "float", "vec3", "floats", "points", "matrix", "choice"
    doc: str
    lo: float | None = None
    lo_incl: bool = True
    hi: float | None = None
    options: tuple = ()
    length: int | None = None   # for "points": how many 3-vectors


def range_text(leaf: Leaf) -> str:
    parts = []
    if leaf.lo is not None:
        parts.append(f"{'>=' if leaf.lo_incl else '>'} {leaf.lo:g}")
    if leaf.hi is not None:
        parts.append(f"<= {leaf.hi:g}")
    return " and ".join(parts)


def in_range(leaf: Leaf, v: float) -> bool:
    if leaf.lo is not None and (v < leaf.lo or (v == leaf.lo and not leaf.lo_incl)):
        return False
    return leaf.hi is None or v <= leaf.hi


def check_leaf(source, key: str, leaf: Leaf, v, n: int | None = None):
    """``v`` checked against ``leaf``; returns the canonical value (floats, lists)."""
    rng = range_text(leaf)
    if leaf.kind == "str":
        if not isinstance(v, str):
            raise ConfigError(source, key, v, "a string")
        return v
    if leaf.kind == "bool":
        if not isinstance(v, bool):
            raise ConfigError(source, key, v, "true or false")
        return v
    if leaf.kind == "choice":
        if v not in leaf.options:
            hint = did_you_mean(v, leaf.options)
            raise ConfigError(source, key, v, f"{hint}one of {', '.join(map(repr, leaf.options))}")
        return v
    if leaf.kind == "int":
        if isinstance(v, bool) or not isinstance(v, int):
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            else:
                raise ConfigError(source, key, v, f"a whole number{' ' + rng if rng else ''}")
        if not in_range(leaf, v):
            raise ConfigError(source, key, v, f"a whole number {rng}")
        return int(v)
    if leaf.kind == "float":
        x = number(source, key, v, f"a number{' ' + rng if rng else ''}")
        if not in_range(leaf, x):
            raise ConfigError(source, key, v, f"a number {rng}")
        return x
    if leaf.kind == "vec3":
        if not (isinstance(v, list) and len(v) == 3):
            raise ConfigError(source, key, v, "a point [x, y, z] in m")
        return [number(source, key, x, "a point [x, y, z] of numbers in m") for x in v]
    if leaf.kind == "points":
        if not (isinstance(v, list) and len(v) == leaf.length and all(isinstance(p, list) and len(p) == 3 for p in v)):
            raise ConfigError(source, key, v, f"{leaf.length} points [[x, y, z], ...] in m")
        return [[number(source, key, x, "points of numbers in m") for x in p] for p in v]
    if leaf.kind == "floats":
        what = f"a number or a list of {n} numbers (one per joint)" if n else "a number or a list of numbers"
        if rng:
            what += f", each {rng}"
        vals = v if isinstance(v, list) else [v]
        if isinstance(v, list) and n is not None and len(v) != n:
            raise ConfigError(source, key, v, what)
        out = [number(source, key, x, what) for x in vals]
        if not all(in_range(leaf, x) for x in out):
            raise ConfigError(source, key, v, what)
        return out if isinstance(v, list) else out[0]
    if leaf.kind == "matrix":
        if not (isinstance(v, list) and len(v) >= 2 and all(isinstance(r, list) for r in v)):
            raise ConfigError(source, key, v, f"a list of >= 2 joint configurations, each a list of {n} rad")
        for r in v:
            if n is not None and len(r) != n:
                raise ConfigError(source, key, v, f"joint configurations of {n} angles [rad] each")
        return [[number(source, key, x, "angles in rad") for x in r] for r in v]
    raise AssertionError(leaf.kind)
