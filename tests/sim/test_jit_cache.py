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


_LOOP_SCRIPT = """
import json, time
import numpy as np, adrcarm
from numba.core import event
from adrcarm.control import kinds, load_controller_config
from adrcarm.plant import Plant
from adrcarm.sim import engine, simulate, simulate_batch
from adrcarm.sim.simulator import plant_kernels
from adrcarm.traj import JointReference

class Compiles(event.Listener):      # every compilation (a load from the disk cache is none)
    def __init__(self):
        self.names = []
    def on_start(self, ev):
        self.names.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev):
        pass

robot = adrcarm.load_robot("jr605")
refs = [JointReference.hold(robot.q_home, d, 2e-4) for d in (0.01, 0.02)]
compiles = Compiles()
event.register("numba:compile", compiles)
out = {}
for kind in ("adrc", "adrc2", "pi"):
    cls = kinds.get(kind).controller_cls
    cfg = load_controller_config(None, kind)
    ctrl = cls(cfg, robot, refs[0])
    plant = Plant(robot)
    t0 = time.perf_counter()
    res = simulate(plant, ctrl, refs[0])
    out.setdefault("first_simulation_s", time.perf_counter() - t0)
    assert res.meta["engine"] == "compiled"
    cc = ctrl.compiled()
    assert engine.serves(plant_kernels(plant), plant.model, cc.params, [t[2] for t in cc.tasks])
    runs = simulate_batch([Plant(robot), Plant(robot)], [cls(cfg, robot, r) for r in refs], refs)
    assert [len(r.time) for r in runs] == [51, 101], runs
for name in ("registered_loop", "registered_batch"):
    d = getattr(engine, name)
    out[name] = [sum(d.stats.cache_hits.values()), sum(d.stats.cache_misses.values())]
out["compiled"] = compiles.names
print(json.dumps(out))
"""


def test_the_package_controllers_loops_and_batches_are_disk_cached_across_processes():
    """The one registered loop and the one registered batch serve every package controller on
    the package plant, a signature per controller class: a second process loads all three of
    each from the disk cache and compiles nothing at all for its runs (not even the typed lists
    of the batch); the generic loop and batch, kernels and tasks passed as values, cannot be
    cached. The first simulation of the second process takes under a second. The user-wide cache is shared with the rest of the suite, so the first process may
    hit already."""
    outs = [subprocess.run([sys.executable, "-c", _LOOP_SCRIPT], capture_output=True, text=True,
                           timeout=900) for _ in range(2)]
    for o in outs:
        assert o.returncode == 0, o.stderr[-2000:]
    second = json.loads(outs[1].stdout.strip().splitlines()[-1])
    assert second.pop("compiled") == []
    assert second.pop("first_simulation_s") < 1.0       # the first run of a new process loads it
    assert second == {name: [3, 0] for name in second} and len(second) == 2, second


def test_two_signatures_saved_at_once_keep_both_entries(tmp_path, monkeypatch):
    """Two savers (threads here, each opening the lock as a process would) store two signatures of
    one package function at the same moment. numba reads, extends and writes a function's index
    without a lock; its index read and its data write are slowed down here so that the two saves
    overlap as they can between pytest-xdist or Dask workers compiling cold: unlocked, the later
    index write drops the first signature and the slower data write leaves the remaining entry
    naming the other signature's file. Locked (adrcarm._infra.jit), both load as their own signature."""
    import threading
    import time

    import numba
    from numba.core import caching, types

    from adrcarm._infra import jit as _jit
    from adrcarm.control import primitives

    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    py_func = primitives._sign.py_func
    disp = numba.njit(py_func)                          # compiled in memory only
    sigs = [(types.float64,), (types.int64,)]
    cres = {}
    for s in sigs:
        disp.compile(s)
        cres[s] = disp.overloads[s]

    slow_data = threading.local()
    load_index, save_data = caching.IndexDataCacheFile._load_index, caching.IndexDataCacheFile._save_data

    def slow_load_index(self):
        out = load_index(self)
        time.sleep(0.3)
        return out

    def slow_save_data(self, name, data):
        if getattr(slow_data, "on", False):
            time.sleep(0.4)
        return save_data(self, name, data)

    monkeypatch.setattr(caching.IndexDataCacheFile, "_load_index", slow_load_index)
    monkeypatch.setattr(caching.IndexDataCacheFile, "_save_data", slow_save_data)

    def save(sig, slow):
        slow_data.on = slow
        _jit._PackageCache(py_func).save_overload(sig, cres[sig])

    first = threading.Thread(target=save, args=(sigs[0], True))
    first.start()
    time.sleep(0.1)                                     # the second reads the index before the first wrote it
    save(sigs[1], False)
    first.join()
    monkeypatch.undo()
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))

    cache = _jit._PackageCache(py_func)
    assert str(tmp_path) in cache.cache_path
    wrong = []
    for s in sigs:
        got = cache.load_overload(s, disp.targetctx)
        if got is None:
            wrong.append(f"the entry of {s} was lost")
        elif got.signature.args != s:
            wrong.append(f"{s} loads the overload of {got.signature.args}")
    assert not wrong, wrong
