"""Studies: a scenario, factors that vary, many runs on Dask, results nobody loses (docs/studies.md).

``load_study(FILE_or_name)`` checks a study file and plans every run; ``run(study, out)`` runs
what is not stored yet (a LocalCluster, an existing Dask scheduler, or this process), keeps the
worst runs' time series, and writes ``runs/`` (Parquet), ``summary.json``, ``study.md`` and the
figures; :func:`robustness_mc` is the shipped Monte Carlo of the paper's robustness claim.
"""

from .design import DISTRIBUTIONS, SAMPLERS, Design, Factor, build_design, parse_factor
from .driver import run_study
from .worker import run_batch
from .runner import robustness_mc, run
from .load import load_study
from .spec import PlannedRun, Study, parse_study, shipped_studies

__all__ = ["DISTRIBUTIONS", "SAMPLERS", "Design", "Factor", "PlannedRun", "Study", "build_design", "load_study",
           "parse_factor", "parse_study", "robustness_mc", "run", "run_batch", "run_study", "shipped_studies"]
