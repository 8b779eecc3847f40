"""Studies: a scenario, factors that vary, many runs on Dask, results nobody loses (docs/studies.md).

``load_study(FILE_or_name)`` checks a study file and plans every run; ``run(study, out)`` runs
what is not stored yet (a LocalCluster, an existing Dask scheduler, or this process), keeps the
worst runs' time series, and writes ``runs/`` (Parquet), ``summary.json``, ``study.md`` and the
figures; :func:`robustness_mc` is the shipped Monte Carlo of the paper's robustness claim.
"""

__all__ = ["DISTRIBUTIONS", "SAMPLERS", "Design", "Factor", "PlannedRun", "Study", "build_design", "load_study",
           "parse_factor", "parse_study", "robustness_mc", "run", "run_batch", "run_study", "shipped_studies"]

from .._infra.lazy import exports as _exports  # noqa: E402

#: each public name -> its module, imported when the name is first read (naming the shipped
#: studies imports neither Dask nor the simulator)
_WHERE = {**dict.fromkeys(("DISTRIBUTIONS", "SAMPLERS", "Design", "Factor", "build_design", "parse_factor"), "design"),
          "run_study": "driver", "run_batch": "worker", "robustness_mc": "runner", "run": "runner",
          "load_study": "load", **dict.fromkeys(("PlannedRun", "Study", "parse_study", "shipped_studies"), "spec")}
__getattr__, __dir__ = _exports(__name__, _WHERE)
