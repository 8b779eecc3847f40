"""Read a study file of any kind: runs (:mod:`adrcarm.study.spec`) or a history match
(:mod:`adrcarm.study.history`), told apart by its ``kind``."""

from __future__ import annotations

from ..errors import ConfigError
from .history import HistoryMatch, parse_history_match
from .spec import Study, parse_study, read_study_file

KINDS = ("runs", "history-matching")


def load_study(path_or_name, *, samples: int | None = None, worst: int | None = None,
               engine: str | None = None) -> Study | HistoryMatch:
    """A checked, planned study (a file or a shipped name): ``kind = "runs"`` (the default) gives a
    :class:`~adrcarm.study.spec.Study`, ``kind = "history-matching"`` a
    :class:`~adrcarm.study.history.HistoryMatch`; ``samples``, ``worst`` and ``engine`` as
    :func:`adrcarm.study.spec.load_study` (a history match's ``samples`` is its first wave)."""
    file, d = read_study_file(path_or_name)
    if engine is not None:
        d = {**d, "engine": engine}
    kind = d.get("kind", "runs")
    if kind == "history-matching":
        return parse_history_match(d, str(file), samples=samples)
    if kind != "runs":
        raise ConfigError(file, "kind", kind, " or ".join(f'"{k}"' for k in KINDS))
    return parse_study({k: v for k, v in d.items() if k != "kind"}, str(file), samples=samples, worst=worst)
