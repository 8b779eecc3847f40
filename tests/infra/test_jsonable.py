"""The one JSON coercion: each file's rule for non-finite numbers and arrays, checked against the
JSON text written by hand (what the files held before the coercers became one)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from adrcarm._infra.jsonable import default, jsonable

VALUES = {"a": np.array([1.0, np.nan]), "b": (1, np.float64(math.inf)), "c": np.int64(3),
          "d": Path("x/y.npz"), "e": [np.bool_(True), -math.inf], "f": np.float32(0.5)}


def test_keep_writes_nan_and_infinity_as_json_does():
    assert json.dumps(jsonable(VALUES)) == ('{"a": [1.0, NaN], "b": [1, Infinity], "c": 3, "d": "x/y.npz", '
                                            '"e": [true, -Infinity], "f": 0.5}')


def test_null_writes_strict_json():
    text = json.dumps(jsonable(VALUES, nonfinite="null"), allow_nan=False)
    assert text == '{"a": [1.0, null], "b": [1, null], "c": 3, "d": "x/y.npz", "e": [true, null], "f": 0.5}'


def test_repr_with_tolist_arrays_keeps_nan_inside_arrays():
    """The resolved gains a run's key is hashed from: a scalar inf as 'inf', an array as tolist."""
    assert jsonable(math.inf, nonfinite="repr") == "inf"
    assert jsonable(-math.inf, nonfinite="repr") == "-inf"
    out = jsonable(np.array([math.inf, 1.0]), nonfinite="repr", arrays="tolist")
    assert out[1] == 1.0 and math.isinf(out[0])
    assert jsonable(np.array([math.inf]), nonfinite="repr") == ["inf"]


def test_default_hook_writes_numpy_and_paths_and_the_rest_as_str():
    hook = default()
    assert json.dumps({"t": np.arange(2.0), "p": Path("a"), "o": object}, default=hook) == \
        '{"t": [0.0, 1.0], "p": "a", "o": "<class \'object\'>"}'
    assert json.dumps(np.float32(np.nan), default=default(nonfinite="null")) == "null"


def test_strict_hook_refuses_what_it_does_not_know():
    with pytest.raises(TypeError):
        json.dumps({"o": object()}, default=default(other=None))
