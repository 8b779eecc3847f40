"""The disk cache of adrcarm's compiled functions cannot serve stale code: a temporary copy of the
package, a cached caller in one module (adrc.eso_correct) of a callee in another
(eso.discrete_eso_correct), an edit of the callee's source, and the caller's new result."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import adrcarm

PROBE = r"""
import json, numpy as np
from adrcarm.control import adrc
z = np.zeros((2, 1)); e = np.zeros(1)
adrc.eso_correct(adrc.ESO_EXACT, z, np.array([1.0]), e, np.array([[0.5], [0.25]]), np.ones(1), False)
print(json.dumps({"z": z[:, 0].tolist(), "hits": sum(adrc.eso_correct.stats.cache_hits.values())}))
"""


def _run(root, cache):
    env = {**os.environ, "PYTHONPATH": str(root), "NUMBA_CACHE_DIR": str(cache)}
    env.pop("ADRCARM_NUMBA_CACHE", None)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                         check=True, cwd=root)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_an_edit_of_a_callee_in_another_module_reaches_its_cached_caller(tmp_path):
    root = tmp_path / "pkg"
    shutil.copytree(Path(adrcarm.__file__).parent, root / "adrcarm",
                    ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "numba-cache"
    first = _run(root, cache)
    second = _run(root, cache)
    assert first["z"] == second["z"] == [0.5, 0.25]      # z -= L (z1 - y) with z1 - y = -1
    assert second["hits"] >= 1                            # the second process loaded the cache
    src = root / "adrcarm" / "control" / "eso.py"
    text = src.read_text()
    old = "            z[i, j] = z[i, j] - le\n"
    assert text.count(old) == 1
    src.write_text(text.replace(old, "            z[i, j] = z[i, j] - 3.0 * le\n"))
    edited = _run(root, cache)
    assert edited["z"] == [1.5, 0.75]                     # the caller runs the edited callee
