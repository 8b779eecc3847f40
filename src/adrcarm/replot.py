"""``adrcarm plot``: redraw the figures of a saved run from its ``.npz`` alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import ConfigError
from .sim import SimResult


def replot(path, out=None) -> list[Path]:
    """Joint tracking (the joint with the largest error), Cartesian path and error of a saved run."""
    from . import plots

    res = SimResult.load(path)
    path = Path(path)
    out = Path(out) if out is not None else path.parent
    eta = np.asarray(res.config.get("robot", {}).get("eta", []), dtype=float)
    for key in ("q_ref", "y_motor"):
        if key not in res:
            raise ConfigError(path, "signals", sorted(res.signals), f"a run with a {key!r} signal")
    if eta.shape != (res["y_motor"].shape[1],):
        raise ConfigError(path, "config.robot.eta", eta.tolist(), "the gear ratios of the run's robot")
    stem = path.stem
    q = res["y_motor"] / eta
    err = np.abs(q - res["q_ref"]).max(axis=0)
    j = int(np.argmax(err))
    label = res.config.get("controller", {}).get("kind", "run")
    files = plots.save_figure(plots.joint_tracking_figure(
        res.time, [{"label": label, "q_ref": res["q_ref"][:, j], "q": q[:, j]}], j + 1,
        f"{stem}: joint {j + 1} (largest error)"), out / f"{stem}_joint{j + 1}")
    if "x_meas" in res and "x_ref" in res:
        fig = plots.cartesian_path_figure(res["x_ref"] * 1e3, [{"label": label, "xyz_mm": res["x_meas"] * 1e3}],
                                          f"{stem}: end-point path")
        files += plots.save_figure(fig, out / f"{stem}_path")
        e = np.linalg.norm(res["x_meas"] - res["x_ref"], axis=1) * 1e3
        files += plots.save_figure(plots.cartesian_error_figure(
            res.time, [{"label": label, "error_mm": e, "joint_max_error_rad": err}], f"{stem}: Cartesian error"),
            out / f"{stem}_error")
    return files
