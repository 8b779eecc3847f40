"""The disk cache of the compiled friction and plant kernels cannot serve stale code.

Numba's own ``cache=True`` keeps an old Stribeck law inside a cached plant kernel after the law
is edited (the robot's friction returns the new 3.0, the plant kernel still the old 1.0). Here a
copy of the package runs in a subprocess three times: twice unchanged (the second run must load
from the cache, or the test would prove nothing), then after an edit of the law in
``robot/_friction.py``: the robot's friction and the plant's kernel (another module) must both
return the edited law.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src" / "adrcarm"

PROBE = r"""
import json, numpy as np, adrcarm
from adrcarm.plant import kernels
from adrcarm.robot import _friction
r = adrcarm.load_robot("jr605")
fr = _friction.friction_table(r.friction_joint, r.friction_motor, r.drives.eta)
v = np.full(6, 0.5)
arm, tau = np.empty(6), np.empty(6)
kernels._rigid_implicit_terms(1e-4, True, fr, np.ones(6), np.zeros(6), v, np.zeros(6), np.zeros(6), arm, tau)
hits = kernels._rigid_implicit_terms.stats.cache_hits
print(json.dumps({"robot": r.friction_joint.torque(v).tolist(), "plant": (-tau).tolist(),
                  "robot_pair": r.friction(v).tolist(), "hits": sum(hits.values())}))
"""


def _run(pkg_root, cache_dir):
    env = dict(os.environ, PYTHONPATH=str(pkg_root), NUMBA_CACHE_DIR=str(cache_dir), ADRCARM_NUMBA_CACHE="1")
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_an_edit_of_the_stribeck_law_reaches_every_cached_caller(tmp_path):
    root = tmp_path / "pkg"
    shutil.copytree(SRC, root / "adrcarm", ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "numba_cache"
    first = _run(root, cache)
    second = _run(root, cache)
    assert second["hits"] > 0, "the second run did not load from the cache: the test would prove nothing"
    assert second["plant"] == first["plant"]

    law = root / "adrcarm" / "robot" / "_friction.py"
    text = law.read_text()
    assert "    F = level * th + Fv * v\n" in text
    law.write_text(text.replace("    F = level * th + Fv * v\n", "    F = 3.0 * (level * th + Fv * v)\n"))
    edited = _run(root, cache)
    for key in ("robot", "plant", "robot_pair"):
        old, new = first[key], edited[key]
        assert all(abs(b - 3.0 * a) <= 1e-12 * abs(a) for a, b in zip(old, new)), (key, old, new)
