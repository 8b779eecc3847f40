"""Helpers for the command-line tests: run ``adrcarm`` as a user would, in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


import adrcarm

SRC = str(Path(adrcarm.__file__).resolve().parents[1])


def cli_env(**extra) -> dict:
    env = {**os.environ, "PYTHONPATH": SRC, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "PYTHONUNBUFFERED": "1"}
    env.update(extra)
    return env


def run_cli(*args, timeout=60, **kw) -> subprocess.CompletedProcess:
    """``python -m adrcarm ARGS`` with this source tree; raises on a hang (timeout)."""
    return subprocess.run([sys.executable, "-m", "adrcarm", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=cli_env(), **kw)


def snapshot(folder: Path) -> dict:
    """Every entry below ``folder`` with its kind, size, mode, mtime and (files) bytes."""
    out = {}
    for p in sorted(folder.rglob("*")):
        st = p.lstat()
        out[str(p.relative_to(folder))] = (st.st_mode, st.st_size, st.st_mtime_ns,
                                           p.read_bytes() if p.is_file() else None)
    return out


def processes_in_group(pgid: int) -> list[int]:
    """Live processes (not zombies) whose process group is ``pgid`` (Linux /proc)."""
    found = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if fields[0] != "Z" and int(fields[2]) == pgid:
            found.append(int(d.name))
    return found
