"""The one coercion of adrcarm's values to what :func:`json.dumps` writes.

NumPy scalars become Python numbers (``np.bool_`` a bool), arrays nested lists, tuples lists, paths
strings; dictionaries and lists are converted member by member. What happens to a float that is
not finite is the caller's choice, since the files differ on purpose:

``nonfinite="keep"``
    ``nan``/``inf`` stay floats (``json.dumps`` writes ``NaN``/``Infinity``): a run's ``.npz``
    config, the resolved ``config.json`` of ``reproduce``.
``nonfinite="null"``
    ``None`` (JSON ``null``): the ``summary.json`` files a reader of strict JSON parses.
``nonfinite="repr"``
    the string ``'nan'``/``'inf'``/``'-inf'``: the resolved gains a run's key is hashed from.

``arrays="values"`` applies that choice inside arrays as well; ``arrays="tolist"`` converts an
array with :meth:`numpy.ndarray.tolist` alone, its non-finite members left floats (the resolved
gains, whose key must not change).

:func:`default` makes the ``default=`` hook of :func:`json.dumps` from the same rules, for an
object ``json`` cannot write itself; ``other=str`` writes anything else as its ``str``,
``other=None`` refuses it (``TypeError``), as ``json`` does.
"""

from __future__ import annotations

import math
from os import PathLike
from typing import Any, Callable, Literal


__all__ = ["jsonable", "default"]

Nonfinite = Literal["keep", "null", "repr"]


def _float(v: float, nonfinite: Nonfinite):
    if math.isfinite(v) or nonfinite == "keep":
        return v
    return None if nonfinite == "null" else repr(v)


def jsonable(v: Any, *, nonfinite: Nonfinite = "keep", arrays: Literal["values", "tolist"] = "values"):
    """``v`` as plain JSON values (see the module's docstring for ``nonfinite`` and ``arrays``)."""
    import numpy as np
    if isinstance(v, np.ndarray):
        out = v.tolist()
        return out if arrays == "tolist" else jsonable(out, nonfinite=nonfinite)
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        return _float(v, nonfinite)
    if isinstance(v, (list, tuple)):
        return [jsonable(x, nonfinite=nonfinite, arrays=arrays) for x in v]
    if isinstance(v, dict):
        return {k: jsonable(x, nonfinite=nonfinite, arrays=arrays) for k, x in v.items()}
    if isinstance(v, PathLike):
        return str(v)
    return v


def default(*, nonfinite: Nonfinite = "keep", other: Callable[[Any], Any] | None = str):
    """A ``json.dumps(default=...)`` hook: NumPy values, tuples and paths as :func:`jsonable`
    converts them; anything else through ``other`` (``None``: ``TypeError``)."""
    import numpy as np

    def hook(o):
        if isinstance(o, (np.ndarray, np.generic, tuple, PathLike)):
            return jsonable(o, nonfinite=nonfinite)
        if other is None:
            raise TypeError(f"{type(o).__name__} is not JSON serialisable")
        return other(o)

    return hook
