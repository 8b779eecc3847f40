"""The command line's start-up: ``adrcarm --help`` and ``adrcarm run --help`` against the bare
interpreter (``python -c pass``), interleaved, medians of the repeats, in one run.

    python benchmarks/bench_startup.py [REPEATS]
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time

CASES = {"python -c pass": ["-c", "pass"], "adrcarm --help": ["-m", "adrcarm", "--help"],
         "adrcarm run --help": ["-m", "adrcarm", "run", "--help"]}


def main(repeats: int = 9) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}   # as installed: .pyc kept
    times = {name: [] for name in CASES}
    for _ in range(repeats + 1):                     # the first round writes the .pyc files; not counted
        for name, argv in CASES.items():
            t0 = time.perf_counter()
            subprocess.run([sys.executable, *argv], env=env, stdout=subprocess.DEVNULL, check=True)
            times[name].append(time.perf_counter() - t0)
    base = statistics.median(times["python -c pass"][1:])
    for name, ts in times.items():
        m = statistics.median(ts[1:])
        print(f"{name:22s} median {m * 1e3:7.1f} ms  ({m / base:4.1f} x python -c pass, {repeats} repeats)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 9)
