"""The per-tick divergence check, compiled (one call instead of eight NumPy reductions)."""

import math

from numba import njit

OK, NONFINITE, TOO_FAST, LOST = 0, 1, 2, 3


@njit(cache=True)
def state_status(q, qd, theta, q_ref, speed_limit, max_error):
    """``(status, joint)``: the first joint whose state is non-finite, faster than its limit, or
    further than ``max_error`` [rad] from its reference; ``(OK, -1)`` otherwise."""
    n = q.size
    for j in range(n):
        if not (math.isfinite(q[j]) and math.isfinite(qd[j]) and math.isfinite(theta[j])):
            return NONFINITE, j
    for j in range(n):
        if abs(qd[j]) > speed_limit[j]:
            return TOO_FAST, j
    worst, jw = 0.0, -1
    for j in range(n):
        e = abs(q[j] - q_ref[j])
        if e > max_error and e > worst:
            worst, jw = e, j
    if jw >= 0:
        return LOST, jw
    return OK, -1
