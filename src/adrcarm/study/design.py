"""Factors, their distributions and the sample designs of a study.

A :class:`Factor` is one dotted key of a scenario (``plant.payload.mass``) with either a
distribution (``uniform``, ``normal``, ``log-uniform``, ``choice``) or a list of values (a grid
sweep). A design is built in the unit cube by a sampler of :mod:`scipy.stats.qmc` (``sobol``,
``lhs``), by SALib's Saltelli scheme (``saltelli``: the design Sobol indices are estimated from),
or not at all (``grid``: the full factorial of the list factors), and each column is mapped to
its factor's values through the distribution's inverse CDF (``scipy.stats``). List factors are
crossed with the sampled design: every grid point gets the same samples.
"""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import dataclass, field


from ..errors import ConfigError

DISTRIBUTIONS = ("uniform", "normal", "log-uniform", "choice")
SAMPLERS = ("sobol", "lhs", "saltelli", "grid")

#: the unit-cube samples are kept this far inside (0, 1), where every inverse CDF is finite
_EPS = 1e-12


@dataclass(frozen=True)
class Factor:
    """One dotted scenario key and how it varies.

    ``kind`` is a distribution of :data:`DISTRIBUTIONS` or ``"grid"`` (a list swept in full).
    ``params`` holds ``low, high`` (uniform, log-uniform), ``mean, std, low, high`` (normal, the
    bounds may be infinite: a truncated normal), or the values (choice, grid).
    """

    key: str
    kind: str
    params: tuple = field(default=())

    @property
    def values(self) -> tuple:
        return self.params if self.kind in ("choice", "grid") else ()

    @property
    def numeric(self) -> bool:
        """Whether the factor's values are numbers (so it can be plotted and analysed)."""
        if self.kind in ("choice", "grid"):
            return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in self.params)
        return True

    def _frozen(self):
        from scipy import stats     # imported when a design is built, not when a study is named

        if self.kind == "uniform":
            lo, hi = self.params
            return stats.uniform(loc=lo, scale=hi - lo)
        if self.kind == "log-uniform":
            lo, hi = self.params
            return stats.loguniform(lo, hi)
        if self.kind == "normal":
            mean, std, lo, hi = self.params
            return stats.truncnorm((lo - mean) / std, (hi - mean) / std, loc=mean, scale=std)
        raise AssertionError(self.kind)

    def from_unit(self, u: np.ndarray) -> list:
        """The factor's values at unit-cube coordinates ``u`` (inverse CDF; equal-probability
        cells for ``choice``)."""
        import numpy as np
        u = np.clip(np.asarray(u, dtype=float), _EPS, 1.0 - _EPS)
        if self.kind == "choice":
            idx = np.minimum((u * len(self.params)).astype(int), len(self.params) - 1)
            return [self.params[i] for i in idx]
        return [float(x) for x in self._frozen().ppf(u)]

    def describe(self) -> str:
        p = self.params
        if self.kind == "uniform":
            return f"uniform [{p[0]:g}, {p[1]:g}]"
        if self.kind == "log-uniform":
            return f"log-uniform [{p[0]:g}, {p[1]:g}]"
        if self.kind == "normal":
            bounds = "" if not (math.isfinite(p[2]) or math.isfinite(p[3])) else f", within [{p[2]:g}, {p[3]:g}]"
            return f"normal (mean {p[0]:g}, std {p[1]:g}{bounds})"
        return f"{self.kind} of {', '.join(map(_fmt, p))}"


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _number(file, key, value, what) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(file, key, value, what)
    return float(value)


def parse_factor(file, key: str, spec) -> Factor:
    """A factor from its TOML form: a list (grid) or a table with ``dist`` and its parameters.

    ``{dist = "uniform", low, high}``, ``{dist = "log-uniform", low > 0, high}``,
    ``{dist = "normal", mean, std > 0, low = -inf, high = +inf}``, ``{dist = "choice", values}``.
    """
    where = f"factors.{key}"
    if isinstance(spec, list):
        if not spec:
            raise ConfigError(file, where, spec, "a non-empty list of values to sweep")
        _same_kind(file, where, spec)
        return Factor(key, "grid", tuple(spec))
    if not isinstance(spec, dict):
        raise ConfigError(file, where, spec, "a list of values (a grid sweep) or a table with dist = "
                          + " | ".join(f'"{d}"' for d in DISTRIBUTIONS))
    dist = spec.get("dist")
    if dist not in DISTRIBUTIONS:
        raise ConfigError(file, f"{where}.dist", dist, "one of " + ", ".join(f'"{d}"' for d in DISTRIBUTIONS))
    allowed = {"uniform": {"low", "high"}, "log-uniform": {"low", "high"},
               "normal": {"mean", "std", "low", "high"}, "choice": {"values"}}[dist]
    for k in spec:
        if k != "dist" and k not in allowed:
            raise ConfigError(file, f"{where}.{k}", spec[k], f"not a parameter of a {dist} distribution "
                              f"(its parameters: {', '.join(sorted(allowed))})")
    need = allowed - ({"low", "high"} if dist == "normal" else set())
    for k in sorted(need):
        if k not in spec:
            raise ConfigError(file, f"{where}.{k}", None, f"missing: a {dist} distribution needs "
                              f"{' and '.join(sorted(need))}")
    if dist == "choice":
        vals = spec["values"]
        if not isinstance(vals, list) or not vals:
            raise ConfigError(file, f"{where}.values", vals, "a non-empty list of values to choose from")
        _same_kind(file, f"{where}.values", vals)
        return Factor(key, "choice", tuple(vals))
    if dist == "normal":
        mean = _number(file, f"{where}.mean", spec["mean"], "a finite number")
        std = _number(file, f"{where}.std", spec["std"], "a standard deviation > 0")
        if std <= 0:
            raise ConfigError(file, f"{where}.std", spec["std"], "a standard deviation > 0")
        lo = _bound(file, f"{where}.low", spec.get("low", -math.inf))
        hi = _bound(file, f"{where}.high", spec.get("high", math.inf))
        if not lo < hi:
            raise ConfigError(file, f"{where}.high", spec.get("high"), f"a bound above low = {lo:g}")
        from scipy import stats

        if stats.norm.cdf((hi - mean) / std) - stats.norm.cdf((lo - mean) / std) < 1e-6:
            raise ConfigError(file, f"{where}.low", spec.get("low"), f"bounds [{lo:g}, {hi:g}] that keep some "
                              f"probability of normal(mean {mean:g}, std {std:g})")
        return Factor(key, "normal", (mean, std, lo, hi))
    lo = _number(file, f"{where}.low", spec["low"], "a finite number")
    hi = _number(file, f"{where}.high", spec["high"], "a finite number")
    if dist == "log-uniform" and lo <= 0:
        raise ConfigError(file, f"{where}.low", spec["low"], "a number > 0 (log-uniform)")
    if not hi > lo:
        raise ConfigError(file, f"{where}.high", spec["high"], f"a number above low = {lo:g}")
    return Factor(key, dist, (lo, hi))


def _bound(file, key, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
        raise ConfigError(file, key, v, "a number (inf allowed)")
    return float(v)


def _same_kind(file, key, values) -> None:
    def kind(v):
        return "number" if isinstance(v, (int, float)) and not isinstance(v, bool) else type(v).__name__

    kinds = {kind(v) for v in values}
    if len(kinds) > 1 or kinds & {"dict"}:
        raise ConfigError(file, key, values, "values of one kind (all numbers, all strings or all booleans)")
    if len(set(map(repr, values))) != len(values):
        raise ConfigError(file, key, values, "values without repeats")


@dataclass(frozen=True)
class Design:
    """The factor values of every sample.

    ``values[i]`` maps factor key -> value of sample ``i``; ``unit`` is the sampled design in the
    unit cube (one column per sampled factor, ``None`` for a pure grid); ``grid_index[i]`` the
    grid point of sample ``i`` and ``row[i]`` its sampled point (or, for a repeated grid, its
    repeat): samples with the same ``row`` share the sampled factors' values and the noise seed
    at every grid point; ``sampler`` and ``base_samples`` say how it was drawn (for the Saltelli
    scheme ``len(values) = base_samples * (D + 2)``).
    """

    factors: tuple[Factor, ...]
    sampler: str
    base_samples: int
    values: tuple[dict, ...]
    unit: np.ndarray | None
    grid_index: tuple[int, ...]
    row: tuple[int, ...]

    def __len__(self) -> int:
        return len(self.values)

    @property
    def sampled(self) -> tuple[Factor, ...]:
        return tuple(f for f in self.factors if f.kind != "grid")

    @property
    def grid(self) -> tuple[Factor, ...]:
        return tuple(f for f in self.factors if f.kind == "grid")


def unit_design(sampler: str, d: int, n: int, seed: int) -> np.ndarray:
    """``n`` points of the ``d``-dimensional unit cube (``n * (d + 2)`` for ``saltelli``)."""
    from scipy.stats import qmc

    if sampler == "sobol":
        with warnings.catch_warnings():
            # a count that is not a power of 2 loses Sobol's balance, not its low discrepancy
            warnings.filterwarnings("ignore", message=".*balance properties.*")
            return qmc.Sobol(d, scramble=True, seed=seed).random(n)
    if sampler == "lhs":
        return qmc.LatinHypercube(d, seed=seed).random(n)
    if sampler == "saltelli":
        from SALib.sample import sobol as saltelli

        problem = {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d}
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*balance properties.*")
            warnings.filterwarnings("ignore", message=".*power of 2.*")
            return saltelli.sample(problem, n, calc_second_order=False, scramble=True, seed=seed)
    raise AssertionError(sampler)


def build_design(factors: tuple[Factor, ...], sampler: str, samples: int, seed: int) -> Design:
    """Sample the factors: the sampled design crossed with the grid of the list factors."""
    import numpy as np
    sampled = [f for f in factors if f.kind != "grid"]
    grid = [f for f in factors if f.kind == "grid"]
    if sampled:
        unit = unit_design(sampler, len(sampled), samples, seed)
        cols = [f.from_unit(unit[:, j]) for j, f in enumerate(sampled)]
        rows = [{f.key: cols[j][i] for j, f in enumerate(sampled)} for i in range(len(unit))]
    else:
        unit, rows = None, [{}]
    points = list(itertools.product(*(f.params for f in grid))) if grid else [()]
    values, gidx, rix, units = [], [], [], []
    for g, point in enumerate(points):
        for i, row in enumerate(rows):
            values.append({**{f.key: v for f, v in zip(grid, point)}, **row})
            gidx.append(g)
            rix.append(i)
            if unit is not None:
                units.append(unit[i])
    return Design(factors=tuple(factors), sampler=sampler, base_samples=samples, values=tuple(values),
                  unit=np.array(units) if unit is not None else None, grid_index=tuple(gidx),
                  row=tuple(rix))
