"""The controllers' compiled tasks run without numba's reference counting: a task only reads and
writes the arrays of records that outlive the run, and counting every array of those records up
and down at every call (atomic operations) cost more than the task's equations."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from adrcarm._infra.jit import njit
from adrcarm.control import kinds
from adrcarm.control._ops import limit_filter
from adrcarm.control.base import position_inputs, reset_feedback, sample_feedback
from adrcarm.control.eso import discrete_eso_correct, discrete_eso_predict, eso_error, euler_eso_predict
from adrcarm.control.primitives import biquad_step, td_step


def _counts_references(fn) -> bool:
    return fn.targetoptions.get("_nrt", True) is not False


@pytest.mark.parametrize("name", kinds.names())
def test_every_kind_s_tasks_compile_without_reference_counting(name):
    tasks = kinds.get(name).tasks
    assert tasks
    assert not [fn.__name__ for fn in tasks if _counts_references(fn)]


def test_the_pieces_the_tasks_call_compile_without_reference_counting():
    pieces = (sample_feedback, position_inputs, reset_feedback, td_step, biquad_step, limit_filter,
              eso_error, euler_eso_predict, discrete_eso_correct, discrete_eso_predict)
    assert not [fn.__name__ for fn in pieces if _counts_references(fn)]


def test_a_function_that_allocates_does_not_compile_without_reference_counting():
    @njit(refcount=False)
    def allocates(n):
        return np.zeros(n)

    with pytest.raises(numba.core.errors.TypingError):
        allocates(3)

    @njit(refcount=False)
    def writes(x):                 # in place: what a task does
        for j in range(x.size):
            x[j] = 2.0 * x[j]

    x = np.arange(3.0)
    writes(x)
    assert x.tolist() == [0.0, 2.0, 4.0]
