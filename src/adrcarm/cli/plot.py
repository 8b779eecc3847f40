"""``adrcarm plot``: redraw the figures of a saved run."""

from __future__ import annotations

from pathlib import Path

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
    from ..replot import replot

    check_input_file(args.result, "result", "a .npz result file written by adrcarm")
    out = args.out if args.out is not None else (args.result.parent if str(args.result.parent) else Path("."))
    check_folder(out, "--out")  # created by replot only once the result file has passed its checks
    files = replot(args.result, out)
    print("wrote " + ", ".join(A.show(f) for f in files))
    return 0
