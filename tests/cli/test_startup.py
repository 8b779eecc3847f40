"""``adrcarm --help`` and ``adrcarm COMMAND --help`` import no compiler and no numerical library:
the parser needs only names (controller kinds, plant presets, experiments, shipped scenarios and
studies), which come from modules that import nothing heavy. Checked on the modules a fresh
interpreter has loaded, not on a time (timings vary on a shared machine)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from adrcarm.cli import COMMANDS

HEAVY = ("numba", "control", "pinocchio", "dask", "distributed", "matplotlib", "scipy", "numpy")

_PROBE = """
import io, json, sys, contextlib
from adrcarm.cli import main
with contextlib.redirect_stdout(io.StringIO()) as out:
    status = main(sys.argv[1:])
print(json.dumps({"status": status, "text": out.getvalue(),
                  "modules": sorted({m.split('.')[0] for m in sys.modules})}))
"""


def _help(*argv: str) -> dict:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(__file__).parents[2] / "src"),
                                                       os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, "-c", _PROBE, *argv, "--help"], capture_output=True, text=True,
                          env=env, timeout=120, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("argv", [(), ("run",), ("study",), ("analyze",)], ids=lambda a: " ".join(a) or "top")
def test_help_imports_no_compiler_and_no_numerical_library(argv):
    r = _help(*argv)
    assert r["status"] == 0 and "usage: adrcarm" in r["text"]
    assert [m for m in HEAVY if m in r["modules"]] == []


def test_every_command_is_listed_and_its_help_names_the_registered_kinds():
    from adrcarm.control import kinds

    top = _help()["text"]
    assert all(c in top for c in COMMANDS)
    run = _help("run")["text"]
    assert f"{{{','.join(kinds.names())}}}" in run          # the --controller choices, from the registry
