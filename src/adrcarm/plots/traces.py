"""The small frozen input records of the figure functions: one run or one study factor each."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class JointTrace:
    """One run of a joint tracking figure: reference and actual angle [rad] (own time [s] optional)."""

    label: str
    q_ref: np.ndarray
    q: np.ndarray
    t: np.ndarray | None = None


@dataclass(frozen=True)
class PathTrace:
    """One run of a path figure: the actual tool path [mm] (its own reference [mm] optional)."""

    label: str
    xyz_mm: np.ndarray
    ref_xyz_mm: np.ndarray | None = None


@dataclass(frozen=True)
class ErrorTrace:
    """One run of a Cartesian error figure: the error norm or vector [mm], optional own time [s]
    and per-joint maximum errors [rad]."""

    label: str
    error_mm: np.ndarray
    t: np.ndarray | None = None
    joint_max_error_rad: np.ndarray | None = None
    panel: str | None = None          # runs with the same panel share one (default: from the label)


@dataclass(frozen=True)
class FactorValues:
    """One factor of a study's factor figure: its name, its value in every finished run per
    controller label (in the order of that controller's metric), and for a categorical factor its
    categories in the order they are drawn (``None``: a numeric factor)."""

    label: str
    x: Mapping[str, Sequence]
    categories: Sequence[str] | None = None


@dataclass(frozen=True)
class SensitivityIndices:
    """One controller of a sensitivity figure: per factor in ``names``, the first-order index
    ``S1`` and either Sobol's total index ``ST`` or SALib's ``delta``, each with the half-width of
    its 95 % confidence interval (``*_conf``); ``None`` where an index was not computed."""

    label: str
    names: Sequence[str]
    S1: Sequence[float | None]
    S1_conf: Sequence[float | None]
    ST: Sequence[float | None] | None = None
    ST_conf: Sequence[float | None] | None = None
    delta: Sequence[float | None] | None = None
    delta_conf: Sequence[float | None] | None = None


def _run_maps(runs, cls) -> list[dict]:
    """The runs (``cls`` traces, or mappings of its field names) as the mappings the figure
    functions read; a field left at ``None`` is left out, a key that is not a field is refused."""
    names = [f.name for f in fields(cls)]
    out = []
    for r in runs:
        if isinstance(r, cls):
            out.append({k: getattr(r, k) for k in names if getattr(r, k) is not None})
        elif isinstance(r, Mapping) and set(r) <= set(names):
            out.append(dict(r))
        else:
            keys = sorted(r) if isinstance(r, Mapping) else type(r).__name__
            raise ValueError(f"a plot run must be a {cls.__name__} (or a dict of {names}), got {keys}")
    return out


