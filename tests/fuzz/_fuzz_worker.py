"""Run fuzz cases in this process and report each outcome on stdout (one JSON line per case).

Usage: ``python _fuzz_worker.py CASES.json START`` runs the cases from index ``START`` on. Before
each case it prints ``START <i>`` and flushes, so that the parent knows which case was running if
the process dies by a signal (a segmentation fault in a compiled library) or hangs.

Outcomes: ``refused`` (an adrcarm error whose message is one line), ``warned`` (a
PlausibilityWarning and no error), ``accepted`` (neither), ``traceback`` (any other exception),
``bad-message`` (an adrcarm error, but a multi-line or empty message, or one that does not name
the file it is about).
"""

from __future__ import annotations

import base64
import json
import os
import sys
import tempfile
import traceback
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "robot"))   # _rbt_util (the UR5 URDF of example-robot-data)

import numpy as np  # noqa: E402

import adrcarm  # noqa: E402
from adrcarm.errors import AdrcarmError, PlausibilityWarning  # noqa: E402


def _classify(fn, file_hint=None):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            value = fn()
        except AdrcarmError as exc:
            msg = str(exc)
            if not msg or "\n" in msg:
                return {"outcome": "bad-message", "message": msg}
            if file_hint is not None and file_hint not in msg:
                return {"outcome": "bad-message", "message": msg, "why": f"does not name {file_hint}"}
            return {"outcome": "refused", "error": type(exc).__name__, "message": msg}
        except Exception as exc:  # noqa: BLE001 - the point: any other exception is a bug
            return {"outcome": "traceback", "error": type(exc).__name__, "message": str(exc)[:300],
                    "where": traceback.format_exc().strip().splitlines()[-3:]}
    plaus = [str(w.message) for w in caught if issubclass(w.category, PlausibilityWarning)]
    if plaus:
        return {"outcome": "warned", "message": plaus[0]}
    return {"outcome": "accepted", "value": type(value).__name__}


def _write(tmp: Path, case) -> Path:
    p = tmp / ("case" + case.get("suffix", ".toml"))
    p.write_bytes(base64.b64decode(case["data"]))
    return p


def _special_path(tmp: Path, sp: str):
    if sp == "fifo":
        p = tmp / "pipe.toml"
        os.mkfifo(p)
        return p
    if sp == "directory":
        p = tmp / "folder.toml"
        p.mkdir()
        return p
    if sp == "missing":
        return tmp / "missing.toml"
    if sp == "symlink loop":
        p = tmp / "loop.toml"
        os.symlink(p, p)
        return p
    if sp == "dangling symlink":
        p = tmp / "dangling.toml"
        os.symlink(tmp / "nowhere.toml", p)
        return p
    if sp == "dev null":
        return Path("/dev/null")
    if sp == "name too long":
        return tmp / ("x" * 300 + ".toml")
    if sp == "NUL in path":
        return str(tmp / "a\x00b.toml")
    if sp == "not a path":
        return 12345
    raise ValueError(sp)


def run_file_case(case, tmp: Path):
    from adrcarm import load_robot
    from adrcarm.control import load_controller_config

    if case["cat"] == "controller_file":
        load = lambda p: load_controller_config(p, case.get("kind", "adrc"))  # noqa: E731
    else:
        load = load_robot
    sp = case.get("special")
    if sp == "drives toml":
        p = tmp / "r.toml"
        p.write_bytes((Path(adrcarm.__file__).parent / "data" / "jr605.toml").read_bytes())
        return _classify(lambda: load_robot(p, drives=p), "drives")
    if sp == "drives builtin":
        return _classify(lambda: load_robot("jr605", drives="x.drives.toml"), "drives")
    if sp == "unknown name":
        return _classify(lambda: load_robot("jr606"), "jr606")
    if sp is not None:
        p = _special_path(tmp, sp)
        hint = None if sp in ("not a path", "NUL in path") else str(p)
        if case["cat"] == "cli_robot":
            return run_cli(p, hint)
        return _classify(lambda: load(p), hint)
    p = _write(tmp, case)
    if case.get("urdf") == "ur5":
        from _rbt_util import ur5_urdf

        urdf = ur5_urdf()
        if urdf is None:
            return {"outcome": "skipped"}
        return _classify(lambda: load_robot(urdf, drives=p), str(p))
    if "drives" in case:
        d = tmp / "case.drives.toml"
        d.write_bytes(base64.b64decode(case["drives"]))
        return _classify(lambda: load_robot(p, drives=d), None)
    if case["cat"] == "cli_robot":
        return run_cli(p, str(p))
    return _classify(lambda: load(p), str(p))


def run_cli(path, hint):
    """``python -m adrcarm robot PATH`` in a child process: exit 2, one line, no traceback."""
    import subprocess

    env = dict(os.environ, PYTHONPATH=os.environ.get("PYTHONPATH", ""))
    try:
        cp = subprocess.run([sys.executable, "-m", "adrcarm", "robot", str(path)], env=env,
                            capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        return {"outcome": "hang", "message": "adrcarm robot did not return within 60 s"}
    err = cp.stderr.strip()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if cp.returncode < 0:
        return {"outcome": "signal", "message": f"killed by signal {-cp.returncode}"}
    if "Traceback" in err:
        return {"outcome": "traceback", "message": err[-400:]}
    if cp.returncode == 0:
        return {"outcome": "accepted", "message": cp.stdout[-200:]}
    if cp.returncode != 2 or len(lines) != 1 or (hint and Path(hint).name not in lines[0]):
        return {"outcome": "bad-message", "message": f"exit {cp.returncode}: {err[-400:]}"}
    return {"outcome": "refused", "message": lines[0]}


def _namespace():
    from adrcarm import load_robot
    from adrcarm.control import CascadeADRC, CascadePI, SecondOrderADRC, load_controller_config
    from adrcarm.control.config import check_config_kind
    from adrcarm.traj import (JointReference, joint_reference, joint_waypoints, line_trajectory,
                              paper_circle)

    r = load_robot("jr605")
    q = np.array(r.q_home)
    ref = JointReference.hold(q, 0.01, 2e-4)
    return {"np": np, "r": r, "q": q, "N": len(r.model.frames), "ref": ref,
            "load_robot": load_robot, "load_controller_config": load_controller_config,
            "check_config_kind": check_config_kind, "CascadeADRC": CascadeADRC,
            "CascadePI": CascadePI, "SecondOrderADRC": SecondOrderADRC,
            "JointReference": JointReference, "joint_reference": joint_reference,
            "joint_waypoints": joint_waypoints, "line_trajectory": line_trajectory,
            "paper_circle": paper_circle}


def run_hypothesis(case, ns):
    """Property: a robot function given a valid (n,) real finite array returns finite arrays; given
    anything else it raises ConfigError. Derandomised: the same examples every run."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
    from hypothesis.extra import numpy as hnp

    from adrcarm.errors import ConfigError

    r, q = ns["r"], ns["q"]
    n, nf = r.n, ns["N"]
    counts = {"examples": 0, "refused": 0, "valid": 0}
    failures = []
    cfg = settings(max_examples=case["examples"], derandomize=True, database=None, deadline=None,
                   suppress_health_check=list(HealthCheck))
    if case["hypothesis"] == "robot_arrays":
        funcs = {"fk": lambda a: r.fk(a), "jacobian": lambda a: r.jacobian(a),
                 "mass_matrix": lambda a: r.mass_matrix(a), "gravity": lambda a: r.gravity(a),
                 "coriolis": lambda a: r.coriolis(q, a), "friction": lambda a: r.friction(a),
                 "inverse_dynamics": lambda a: r.inverse_dynamics(q, a, a),
                 "forward_dynamics": lambda a: r.forward_dynamics(q, q * 0, a)}
        dtypes = st.sampled_from([np.float64, np.float32, np.int64, np.complex128, np.bool_])
        shapes = st.sampled_from([(n,), (n, 1), (1, n), (2, n), (n - 1,), (n + 1,), (), (0,)])
        arrays = st.tuples(dtypes, shapes).flatmap(
            lambda ds: hnp.arrays(ds[0], ds[1], elements=None if ds[0] is not np.float64 else
                                  st.floats(allow_nan=True, allow_infinity=True, width=64)))

        @cfg
        @given(name=st.sampled_from(sorted(funcs)), a=arrays)
        def prop(name, a):
            counts["examples"] += 1
            ok_type = a.shape == (n,) and a.dtype.kind in "iuf"
            mag = float(np.max(np.abs(a.astype(float)), initial=0.0)) if ok_type else 0.0
            if ok_type and bool(np.all(np.isfinite(a.astype(float)))) and 1e150 <= mag:
                counts["examples"] -= 1   # |x| >= 1e150: documented as either refused or not
                return
            valid = ok_type and bool(np.all(np.isfinite(a.astype(float))))
            try:
                out = funcs[name](a)
            except ConfigError:
                if valid:
                    failures.append(f"{name}({a!r}) refused a valid input")
                counts["refused"] += 1
                return
            except Exception as exc:  # noqa: BLE001
                failures.append(f"{name}({a!r}): {type(exc).__name__}: {exc}")
                return
            if not valid:
                failures.append(f"{name}({a!r}) accepted an invalid input")
            elif mag < 1e100 and not np.all(np.isfinite(out)):
                failures.append(f"{name}({a!r}) returned non-finite values")
            counts["valid"] += 1
    else:
        @cfg
        @given(fid=st.one_of(st.integers(-2**70, 2**70), st.integers(-3, nf + 3),
                             st.text(max_size=8), st.sampled_from(["tool", "flange", "dh3"]),
                             st.floats(allow_nan=True), st.booleans(), st.none()))
        def prop(fid):
            counts["examples"] += 1
            valid = fid is None or (isinstance(fid, int) and not isinstance(fid, bool)
                                    and 0 <= fid < nf) or (isinstance(fid, str)
                                                           and r.model.existFrame(fid))
            try:
                T = r.fk(q, frame=fid)
                J = r.jacobian(q, frame=fid)
            except ConfigError:
                if valid:
                    failures.append(f"frame={fid!r} refused")
                counts["refused"] += 1
                return
            except Exception as exc:  # noqa: BLE001
                failures.append(f"frame={fid!r}: {type(exc).__name__}: {exc}")
                return
            if not valid:
                failures.append(f"frame={fid!r} accepted")
            elif not (np.all(np.isfinite(T)) and np.all(np.isfinite(J))):
                failures.append(f"frame={fid!r}: non-finite result")
            counts["valid"] += 1
    prop()
    if failures:
        return {"outcome": "traceback", "message": "; ".join(failures[:5]), **counts}
    return {"outcome": "ok", **counts}


def main():
    cases = json.loads(Path(sys.argv[1]).read_text())
    start = int(sys.argv[2])
    ns = None
    for i in range(start, len(cases)):
        case = cases[i]
        print(f"START {i}", flush=True)
        with tempfile.TemporaryDirectory() as d:
            tmp = Path(d)
            if "expr" in case or "hypothesis" in case:
                if ns is None:
                    ns = _namespace()
                if "hypothesis" in case:
                    res = run_hypothesis(case, ns)
                else:
                    res = _classify(lambda: eval(case["expr"], dict(ns)))  # noqa: S307 - our own cases
            else:
                res = run_file_case(case, tmp)
        print("RESULT " + json.dumps({"i": i, **res}), flush=True)


if __name__ == "__main__":
    main()
