"""Study files: a scenario, the factors that vary, the sampler, the controllers and the metrics.

A study TOML (docs/studies.md)::

    name = "payload-sweep"
    scenario = "circle"            # a shipped scenario, a path (relative to this file), or a table
    controllers = ["adrc", "pi"]   # compared on the same samples and noise seeds
    samples = 256
    sampler = "sobol"              # sobol | lhs | saltelli | grid
    seed = 1
    metric = "cartesian_max_error_mm"
    tolerance = 0.05               # in the metric's unit: the share of runs within it is reported
    worst = 3                      # time series kept for the worst runs of each controller
    [set]                          # dotted keys fixed for every run
    duration = 2.0
    [factors]
    "plant.payload.mass" = { dist = "uniform", low = 0.0, high = 6.0 }
    "plant.friction_scale" = { dist = "log-uniform", low = 0.5, high = 2.0 }
    "plant.encoder_bits" = [15, 17]   # a list: swept in full, crossed with the samples

:func:`load_study` checks all of it and resolves every run up front, so a factor value the
scenario refuses (a negative mass, an unknown key) stops the study before anything runs, with one
:class:`~adrcarm.errors.ConfigError` naming the study file, the factor, the value and what would
be right.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from .._infra.schema import did_you_mean, unknown_key
from ..errors import ConfigError
from .._infra.toml import read_toml
from .design import DISTRIBUTIONS, SAMPLERS, Design, Factor, build_design, parse_factor

DEFAULT_METRIC = "cartesian_max_error_mm"
TOP_KEYS = ("name", "description", "scenario", "set", "controllers", "factors", "samples", "sampler",
            "seed", "metrics", "metric", "tolerance", "worst", "engine")


def studies_dir() -> Path:
    return Path(str(resources.files("adrcarm") / "data" / "studies"))


def shipped_studies() -> dict[str, Path]:
    d = studies_dir()
    return {f.stem: f for f in sorted(d.glob("*.toml"))} if d.is_dir() else {}


@dataclass(frozen=True)
class PlannedRun:
    """One run of a study: which sample, which controller, its factor values, its RunSpec."""

    sample: int
    grid: int
    controller: str
    seed: int
    factors: dict
    spec: Any          # adrcarm.scenario.RunSpec (small, picklable)
    key: str


@dataclass(frozen=True)
class Study:
    """A checked study file; :attr:`runs` holds every run, samples x controllers."""

    name: str
    description: str
    source: str
    scenario_source: str
    factors: tuple[Factor, ...]
    sampler: str
    samples: int
    seed: int
    controllers: tuple[str, ...]
    metrics: tuple[str, ...] | None     # None: every column of Metrics.to_row()
    metric: str
    tolerance: float
    worst: int
    engine: str | None
    design: Design = field(repr=False, compare=False)
    runs: tuple[PlannedRun, ...] = field(repr=False, compare=False)
    #: the scenario with the fixed settings and the compared controllers, before any factor is set
    base: dict | None = field(default=None, repr=False, compare=False)

    def plan_values(self, values: list[dict]) -> list[PlannedRun]:
        """The runs of further design points (factor key -> value each; sample ``i`` of them runs
        with noise seed ``scenario seed + i``), planned and checked as the file's own samples."""
        design = Design(self.factors, self.sampler, len(values), tuple(values), None,
                        tuple([0] * len(values)), tuple(range(len(values))))
        return _plan(self.source, self.base, self.scenario_source, design, self.controllers, self.engine)

    def describe(self) -> dict:
        """The study as plain data (for summary.json and study.md)."""
        return {"name": self.name, "description": self.description, "file": self.source,
                "scenario": self.scenario_source, "sampler": self.sampler, "samples": self.samples,
                "seed": self.seed, "controllers": list(self.controllers), "metric": self.metric,
                "tolerance": self.tolerance, "worst": self.worst, "runs": len(self.runs),
                "design_points": len(self.design),
                "factors": [{"key": f.key, "kind": f.kind, "params": list(f.params), "text": f.describe()}
                            for f in self.factors]}


def _flatten(file, table: dict, prefix: str, leaf) -> dict:
    """Dotted keys of a (possibly nested) table; ``leaf(v)`` says where a value starts."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict) and not leaf(v):
            if not v:
                raise ConfigError(file, key, v, "a value or a factor, not an empty table")
            out.update(_flatten(file, v, key, leaf))
        else:
            out[key] = v
    return out


def _int(file, key, v, lo, what):
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ConfigError(file, key, v, what)
    return v


def _scenario_dict(file, value, base: Path) -> tuple[dict, str]:
    from ..scenario import load_scenario_dict

    if isinstance(value, dict):  # inline: its relative paths are beside the study file
        return dict(value), str(file)
    if not isinstance(value, str):
        raise ConfigError(file, "scenario", value, "a shipped scenario name, a .toml path or a [scenario] table")
    cand = base / value
    if value.endswith(".toml") and not Path(value).is_absolute() and cand.is_file():
        value = str(cand)
    return load_scenario_dict(value)


def read_study_file(path_or_name) -> tuple[Path, dict]:
    """The file and parsed TOML of a study (a file or a shipped name such as ``robustness-mc``)."""
    s = str(path_or_name)
    shipped = shipped_studies()
    if s in shipped:
        file = shipped[s]
    else:
        file = Path(s)
        if not file.is_file():
            hint = did_you_mean(s, shipped)
            raise ConfigError(file, "<file>", s, f"not a study file; {hint}give a .toml path or one of the "
                              f"shipped studies: {', '.join(shipped) or 'none'}")
    return file, read_toml(file)


def load_study(path_or_name, *, samples: int | None = None, worst: int | None = None,
               engine: str | None = None) -> Study:
    """Read, check and plan a study of runs (a file or a shipped name such as ``robustness-mc``);
    :func:`adrcarm.study.load.load_study` also reads the other kinds.

    ``samples`` replaces the file's sample count (a quick version of a shipped study), ``worst``
    its number of worst runs per controller whose series are kept, ``engine`` the simulation
    engine every run is passed to (``simulate(engine=...)``; default: the file's, else simulate's).
    """
    file, d = read_study_file(path_or_name)
    if engine is not None:
        d = {**d, "engine": engine}
    if d.get("kind", "runs") != "runs":
        raise ConfigError(file, "kind", d["kind"], '"runs" here (adrcarm.study.load.load_study reads every kind)')
    d = {k: v for k, v in d.items() if k != "kind"}
    return parse_study(d, str(file), samples=samples, worst=worst)


def parse_study(d: dict, file: str, *, samples: int | None = None, worst: int | None = None) -> Study:
    """A study from its parsed TOML ``d`` (read from ``file``)."""
    from ..scenario import resolve, set_dotted
    from ..scenario.schema import CONTROLLER_KINDS

    for k in d:
        if k not in TOP_KEYS:
            raise unknown_key(file, "", k, d[k], TOP_KEYS, listing="known")
    if "scenario" not in d:
        raise ConfigError(file, "scenario", None, "missing: a shipped scenario name, a .toml path or a "
                          "[scenario] table")
    base_dict, scen_source = _scenario_dict(file, d["scenario"], Path(file).parent)

    # fixed settings, then the controllers to compare
    fixed = d.get("set", {})
    if not isinstance(fixed, dict):
        raise ConfigError(file, "set", fixed, "a table of dotted scenario keys and values")
    for key, value in _flatten(file, fixed, "", lambda v: False).items():
        base_dict = _blame(file, f"set.{key}", value, lambda: set_dotted(base_dict, key, value))
    scen_ctrls = base_dict.get("controllers") if isinstance(base_dict.get("controllers"), dict) else {}
    ctrls = d.get("controllers", list(scen_ctrls))
    if not (isinstance(ctrls, list) and ctrls and all(isinstance(c, str) for c in ctrls)):
        raise ConfigError(file, "controllers", ctrls, "a non-empty list of controller names, e.g. "
                          '["adrc", "pi"] (the scenario\'s [controllers.NAME] or a kind: '
                          f"{', '.join(CONTROLLER_KINDS)})")
    if len(set(ctrls)) != len(ctrls):
        raise ConfigError(file, "controllers", ctrls, "names without repeats")
    for c in ctrls:
        if c not in scen_ctrls and c not in CONTROLLER_KINDS:
            raise ConfigError(file, "controllers", c, "a controller of the scenario "
                              f"({', '.join(scen_ctrls) or 'none'}) or a kind ({', '.join(CONTROLLER_KINDS)})")
    base_dict = dict(base_dict)
    base_dict["controllers"] = {c: scen_ctrls.get(c, {"kind": c}) for c in ctrls}

    # factors
    ftable = d.get("factors", {})
    if not isinstance(ftable, dict) or not ftable:
        raise ConfigError(file, "factors", ftable, "a [factors] table with at least one dotted scenario "
                          'key, e.g. "plant.payload.mass" = { dist = "uniform", low = 0, high = 6 }')
    flat = _flatten(file, ftable, "", lambda v: "dist" in v)
    factors = []
    for key, spec in flat.items():
        if key.startswith("controllers.") and key.split(".")[1] not in base_dict["controllers"]:
            raise ConfigError(file, f"factors.{key}", spec, "a key of a compared controller "
                              f"({', '.join(ctrls)})")
        f = parse_factor(file, key, spec)
        _blame(file, f"factors.{key}", spec, lambda: set_dotted(base_dict, key, f.params[0]))
        factors.append(f)
    factors = tuple(factors)
    sampled = [f for f in factors if f.kind != "grid"]

    sampler = d.get("sampler", "sobol" if sampled else "grid")
    if sampler not in SAMPLERS:
        raise ConfigError(file, "sampler", sampler, "one of " + ", ".join(f'"{x}"' for x in SAMPLERS))
    if sampler == "grid" and sampled:
        raise ConfigError(file, f"factors.{sampled[0].key}", flat[sampled[0].key],
                          'a list of values: sampler = "grid" sweeps lists (for distributions use '
                          'sampler = "sobol", "lhs" or "saltelli")')
    if sampler != "grid" and not sampled:
        raise ConfigError(file, "sampler", sampler, 'grid (every factor is a list), or give a factor a '
                          f"distribution ({', '.join(DISTRIBUTIONS)})")
    if sampler == "saltelli" and len(factors) != len(sampled):
        grid = next(f for f in factors if f.kind == "grid")
        raise ConfigError(file, f"factors.{grid.key}", list(grid.params), 'a distribution: sampler = '
                          '"saltelli" estimates Sobol indices of distributions (use dist = "choice" for a '
                          "discrete factor)")
    if samples is not None:
        n = samples
    elif sampler == "grid":
        n = _int(file, "samples", d.get("samples", 1), 1, "a whole number >= 1 (repeats of the grid)")
    else:
        if "samples" not in d:
            raise ConfigError(file, "samples", None, f"missing: how many samples the {sampler} sampler draws")
        n = d["samples"]
    n = _int(file, "samples", n, 1, "a whole number >= 1")
    seed = _int(file, "seed", d.get("seed", 0), 0, "a whole number >= 0")

    metrics = d.get("metrics")
    if metrics is not None and not (isinstance(metrics, list) and metrics and all(isinstance(m, str) for m in metrics)):
        raise ConfigError(file, "metrics", metrics, "a non-empty list of metric names (docs/studies.md)")
    metric = d.get("metric", DEFAULT_METRIC)
    if not isinstance(metric, str):
        raise ConfigError(file, "metric", metric, "a metric name, e.g. cartesian_max_error_mm")
    if metrics is not None and metric not in metrics:
        metrics = [metric, *metrics]
    tol = d.get("tolerance", 0.05)
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not tol > 0:
        raise ConfigError(file, "tolerance", tol, "a number > 0 in the metric's unit")
    worst = _int(file, "worst", d.get("worst", 3) if worst is None else worst, 0,
                 "a whole number >= 0 (runs per controller)")
    engine = d.get("engine")
    if engine is not None:
        from ..sim.simulator import ENGINES

        if not isinstance(engine, str) or engine not in ENGINES:
            raise ConfigError(file, "engine", engine, f"one of {', '.join(ENGINES)} (the simulation engine)")

    _check_values(file, base_dict, scen_source, factors)
    design = build_design(factors, sampler, n, seed)
    if sampler == "grid" and n > 1:  # repeats of a grid differ by their noise seed only
        g = len(design.values)
        design = Design(factors, sampler, n, design.values * n, None, design.grid_index * n,
                        tuple(r for r in range(n) for _ in range(g)))
    runs = _plan(file, base_dict, scen_source, design, ctrls, engine)
    _check_metrics(file, metrics, metric, runs[0].spec)
    name = d.get("name", Path(file).stem)
    return Study(name=str(name), description=str(d.get("description", "")), source=file,
                 scenario_source=scen_source, factors=factors, sampler=sampler, samples=n, seed=seed,
                 controllers=tuple(ctrls), metrics=tuple(metrics) if metrics else None, metric=metric,
                 tolerance=float(tol), worst=worst, engine=engine, design=design, runs=tuple(runs),
                 base=base_dict)


def _blame(file, where: str, value, fn):
    """Run ``fn``; a ConfigError from the scenario becomes one that names the study file."""
    try:
        return fn()
    except ConfigError as exc:
        raise ConfigError(file, where, value, f"{exc.expected} (scenario key {exc.key})") from None


def _check_values(file, base: dict, source: str, factors) -> None:
    """Each factor's bounds (or each of its values) must resolve: a mistake names the bound."""
    from ..scenario import resolve, set_dotted

    for f in factors:
        if f.kind in ("uniform", "log-uniform"):
            tries = [("low", f.params[0]), ("high", f.params[1])]
        elif f.kind == "normal":
            tries = [(k, v) for k, v in (("low", f.params[2]), ("high", f.params[3])) if abs(v) != float("inf")]
            tries = tries or [("mean", f.params[0])]
        else:
            tries = [("values" if f.kind == "choice" else "", v) for v in f.params]
        for name, v in tries:
            try:
                resolve(set_dotted(base, f.key, v), source)
            except ConfigError as exc:
                where = f"factors.{f.key}" + (f".{name}" if name else "")
                raise ConfigError(file, where, v, f"{exc.expected} (scenario key {exc.key})") from None


def _plan(file, base: dict, source: str, design: Design, ctrls, engine) -> list[PlannedRun]:
    from ..scenario import resolve, set_dotted

    base_seed = int(base.get("seed", 0)) if isinstance(base.get("seed", 0), int) else 0
    runs: list[PlannedRun] = []
    by_name = {}
    for i, values in enumerate(design.values):
        d = base
        for key, v in values.items():
            d = set_dotted(d, key, v)
        # the same noise for every controller of a sample, and for a sampled point at every grid point
        seed = values.get("seed", base_seed + design.row[i])
        if "seed" not in values:
            d = set_dotted(d, "seed", seed)
        try:
            scen = resolve(d, source)
        except ConfigError as exc:
            if exc.key in values:
                raise ConfigError(file, f"factors.{exc.key}", exc.value, f"{exc.expected} "
                                  f"(sample {i} of the design)") from None
            raise ConfigError(file, "scenario", exc.key, f"a scenario that resolves: {exc}") from None
        by_name = {r.controller.name: r for r in scen.runs(engine=engine)}
        for c in ctrls:
            spec = by_name[c]
            runs.append(PlannedRun(sample=i, grid=design.grid_index[i], controller=c, seed=int(seed),
                                   factors=dict(values), spec=spec, key=spec.key()))
    return runs


def _check_metrics(file, metrics, metric, spec) -> None:
    from .rows import metric_columns

    known = metric_columns(spec)
    for m in [metric, *(metrics or [])]:
        if m not in known:
            hint = did_you_mean(m, known)
            raise ConfigError(file, "metrics" if m != metric or metrics else "metric", m,
                              f"{hint}one of {', '.join(known)}")
