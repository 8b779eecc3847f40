"""``adrcarm reproduce``: every experiment of the paper, its figures and summaries."""

from __future__ import annotations

from pathlib import Path

from . import _args as A


def add_parser(sub) -> None:
    r = sub.add_parser("reproduce", help="run every experiment of the paper and write figures and summaries",
                       description="Run Figs. 9-12, Table 3 and the robustness study on the paper and ideal "
                       "plants; write PNG/SVG figures, summary.md (ours beside the paper's), summary.json, "
                       "the raw time series (runs/*.npz) and config.json into --out. The files of the "
                       "previous run in --out are replaced as a set; other files there are left alone.")
    r.add_argument("--out", type=A.path, default=Path("out"),
                   help="output folder (default: out; created; locked while the run writes it)")
    r.add_argument("--quick", action="store_true",
                   help="short runs that check the pipeline (w = 2 and 8 rad/s, 3 repeatability cycles; "
                   "not the paper's numbers)")
    r.add_argument("--config", type=A.path, help="gains TOML overriding the defaults ([adrc], [pi] tables; "
                   "start from: adrcarm config --template)")
    r.add_argument("--workers", type=A.workers, default=2, help="processes to run scenarios in (default 2)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    from ..experiments import reproduce

    A.check_config(args.config)
    s = reproduce(args.out, quick=args.quick, workers=args.workers,
                  controller_config=str(args.config) if args.config else None,
                  progress=not args.no_progress)
    print(f"wrote {len(s['files'])} figure files, summary.md, summary.json, config.json and the "
          f"runs/ of every simulation into {A.show(args.out)} in {s['wall_time_s']:.1f} s")
    A.warn(s.get("warning"))
    return 0
