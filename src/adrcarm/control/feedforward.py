"""Current feedforward from the nominal model along the reference (Eq. 8-11).

The paper computes the inverse dynamics in a "background program" and reads the stored table in
real time. :func:`feedforward_current` builds that table before the run; a controller reads row
``k`` at tick ``k``.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError

__all__ = ["feedforward_current", "FF_MODES"]

FF_MODES = ("full", "gravity", "off")


def feedforward_current(robot, ref, mode: str = "full") -> np.ndarray:
    """Feedforward current ``u_ff = I_pre`` [A], shape ``(N, n)``, Eq. 10-11.

    Parameters
    ----------
    robot : Robot
        The controller's **nominal** model (never the plant's true robot).
    ref : JointReference
        Joint-side reference ``q, qd, qdd`` sampled at the simulator tick.
    mode : {"full", "gravity", "off"}
        ``"full"``: ``I_pre = tau_pre / (eta k_m)`` with ``tau_pre = robot.inverse_dynamics(q, qd,
        qdd)`` row by row (``robot.inverse_dynamics_rows``; links, payload, armature
        ``eta^2 J_m``, joint and motor friction): the joint-side
        torque expressed as motor current, ``Lambda tau / k_m`` of Eq. 3/5/10.
        ``"gravity"``: ``g(q) / (eta k_m)`` only. ``"off"``: zeros.

    Returns
    -------
    ndarray
        ``(N, n)`` currents [A].
    """
    if mode not in FF_MODES:
        raise ConfigError(None, "feedforward", mode, f"one of {FF_MODES}")
    q = np.asarray(ref.q, dtype=float)
    N, n = q.shape
    out = np.zeros((N, n))
    if mode == "off":
        return out
    scale = 1.0 / (robot.drives.eta * robot.drives.k_m)
    if mode == "gravity":
        for k in range(N):          # once before the run (the paper's background program)
            out[k] = robot.gravity(q[k])
    else:
        qd = np.asarray(ref.qd, dtype=float)
        qdd = np.asarray(ref.qdd, dtype=float)
        rows = getattr(robot, "inverse_dynamics_rows", None)
        if rows is not None:        # a Robot: the whole path in one call
            out = rows(q, qd, qdd)
        else:                       # any object with the single-row inverse_dynamics
            for k in range(N):
                out[k] = robot.inverse_dynamics(q[k], qd[k], qdd[k])
    out *= scale
    return out
