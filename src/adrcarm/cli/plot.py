"""``adrcarm plot``: redraw the figures of a saved run from its ``.npz`` alone."""

from __future__ import annotations

from pathlib import Path


from ..errors import ConfigError
from . import _args as A


def add_parser(sub) -> None:
    pl = sub.add_parser("plot", help="redraw the figures of a saved run (runs/*.npz)",
                        description="Redraw joint tracking, the Cartesian error along the path and the error "
                        "against time of a result file written by adrcarm run/reproduce.")
    pl.add_argument("result", type=A.path, help="a .npz result file")
    pl.add_argument("--out", type=A.path, help="output folder (default: beside the result file; created)")


def run(args) -> int:
    from .._infra.files import check_input_file
    from .._infra.outdir import check_folder

    check_input_file(args.result, "result", "a .npz result file written by adrcarm")
    out = args.out if args.out is not None else (args.result.parent if str(args.result.parent) else Path("."))
    check_folder(out, "--out")  # created by replot only once the result file has passed its checks
    files = replot(args.result, out)
    print("wrote " + ", ".join(A.show(f) for f in files))
    return 0


#: the signals a redraw needs, with the number of columns (None: one per joint)
REQUIRED = {"q_ref": None, "y_motor": None, "x_ref": 3, "x_meas": 3}


def check_signals(res, path) -> int:
    """Refuse a result whose time or needed signals are missing, misshapen or not finite.

    Returns the number of joints. The message names the signal (and the first bad sample)."""
    import numpy as np
    t = np.asarray(res.time)
    if t.ndim != 1 or t.size < 2:
        raise ConfigError(path, "time", f"shape {t.shape}", "a time vector of at least 2 samples")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ConfigError(path, "time", f"{t[bad[0]]} at sample {bad[0]}", "finite times [s]")
    if np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise ConfigError(path, "time", f"{t[k + 1]} after {t[k]} at sample {k + 1}", "increasing times [s]")
    n = None
    for key, cols in REQUIRED.items():
        if key not in res:
            raise ConfigError(path, f"signal/{key}", "missing",
                              f"a run with a {key!r} signal (it has {', '.join(sorted(res.signals)) or 'none'})")
        a = np.asarray(res[key])
        want = cols if cols is not None else (n or (a.shape[1] if a.ndim == 2 else 0))
        if a.ndim != 2 or a.shape[0] != t.size or a.shape[1] != want or want == 0:
            raise ConfigError(path, f"signal/{key}", f"shape {a.shape}",
                              f"({t.size}, {want or 'n'}): one row per time sample")
        if cols is None:
            n = a.shape[1]
        if not np.issubdtype(a.dtype, np.number) or np.iscomplexobj(a):
            raise ConfigError(path, f"signal/{key}", f"dtype {a.dtype}", "real numbers")
        fin = np.isfinite(a)
        if not fin.all():
            k, j = np.argwhere(~fin)[0]
            raise ConfigError(path, f"signal/{key}", f"{a[k, j]} at t = {t[k]:.6g} s, column {j + 1}",
                              "finite samples (a diverged or damaged run cannot be redrawn)")
    return int(n)


def replot(path, out=None) -> list[Path]:
    """Joint tracking (the joint with the largest error), the Cartesian error along the path and
    against time of a saved run; returns the files written (PNG and SVG of each)."""
    import numpy as np
    from .. import plots
    from ..sim import SimResult

    path = Path(path)
    res = SimResult.load(path)
    out = Path(out) if out is not None else path.parent
    n = check_signals(res, path)
    cfg = res.config if isinstance(res.config, dict) else {}
    robot = cfg.get("robot") if isinstance(cfg.get("robot"), dict) else {}
    try:
        eta = np.asarray(robot.get("eta", []), dtype=float).ravel()
    except (TypeError, ValueError):
        eta = np.array([])
    if eta.shape != (n,) or not np.all(np.isfinite(eta)) or np.any(eta == 0):
        raise ConfigError(path, "config.robot.eta", eta.tolist(), f"the {n} non-zero gear ratios of the run's robot")
    stem = path.stem
    q = res["y_motor"] / eta
    err = np.abs(q - res["q_ref"]).max(axis=0)
    j = int(np.argmax(err))
    ctrl = cfg.get("controller", {})
    label = str(ctrl.get("kind", "run")) if isinstance(ctrl, dict) else "run"
    files = plots.save_figure(plots.joint_tracking_figure(
        res.time, [{"label": label, "q_ref": res["q_ref"][:, j], "q": q[:, j]}], j + 1,
        f"{stem}: joint {j + 1} (largest error)"), out / f"{stem}_joint{j + 1}")
    fig = plots.cartesian_path_figure(res["x_ref"] * 1e3, [{"label": label, "xyz_mm": res["x_meas"] * 1e3}],
                                      f"{stem}: Cartesian error along the path")
    files += plots.save_figure(fig, out / f"{stem}_path")
    e = np.linalg.norm(res["x_meas"] - res["x_ref"], axis=1) * 1e3
    files += plots.save_figure(plots.cartesian_error_figure(
        res.time, [{"label": label, "error_mm": e, "joint_max_error_rad": err}], f"{stem}: Cartesian error"),
        out / f"{stem}_error")
    return files
