"""The robot's public functions refuse bad arguments with one clear error, and stay cheap.

Segfault-prone calls (frame ids Pinocchio does not check) also run in child processes in
tests/fuzz; here they are checked in-process against the error they must raise.
"""

from __future__ import annotations

import math
import subprocess
import sys
import timeit

import numpy as np
import pinocchio as pin
import pytest

from adrcarm.errors import ConfigError, KinematicsError, PlausibilityWarning

FUNCS = {
    "fk": lambda r, a, q: r.fk(a),
    "jacobian": lambda r, a, q: r.jacobian(a),
    "jacobian_dot_qd": lambda r, a, q: r.jacobian_dot_qd(q, a),
    "mass_matrix": lambda r, a, q: r.mass_matrix(a),
    "gravity": lambda r, a, q: r.gravity(a),
    "coriolis": lambda r, a, q: r.coriolis(q, a),
    "friction": lambda r, a, q: r.friction(a),
    "inverse_dynamics": lambda r, a, q: r.inverse_dynamics(q, q * 0, a),
    "forward_dynamics": lambda r, a, q: r.forward_dynamics(q, q * 0, a),
}


@pytest.fixture
def q(jr605):
    return np.array(jr605.q_home)


@pytest.mark.parametrize("name", sorted(FUNCS))
@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "(2, 6)", "(6, 1)", "(5,)", "complex",
                                 "text", "bool", "huge"])
def test_every_function_refuses_bad_arrays(jr605, q, name, bad):
    a = {"nan": np.where(np.arange(6) == 2, np.nan, q), "inf": np.full(6, np.inf),
         "-inf": -np.full(6, np.inf), "(2, 6)": np.zeros((2, 6)), "(6, 1)": np.zeros((6, 1)),
         "(5,)": np.zeros(5), "complex": q + 0j, "text": "abcdef", "bool": np.ones(6, bool),
         "huge": np.full(6, 1e308)}[bad]
    with pytest.raises(ConfigError) as info:
        FUNCS[name](jr605, a, q)
    msg = str(info.value)
    assert msg.startswith(f"jr605.{name}()") and "\n" not in msg
    assert "6 real, finite" in msg


def test_the_message_names_the_bad_entry(jr605, q):
    with pytest.raises(ConfigError, match=r"jr605.fk\(\): q = .*: .*entry 3 is nan"):
        jr605.fk(np.where(np.arange(6) == 2, np.nan, q))


def test_valid_inputs_of_other_types_still_work(jr605, q):
    T = jr605.fk(q)
    np.testing.assert_allclose(jr605.fk(list(q)), T, atol=0)
    np.testing.assert_allclose(jr605.fk(q.astype(np.float32)), jr605.fk(q.astype(np.float32)
                                                                          .astype(float)), atol=0)
    np.testing.assert_allclose(jr605.fk(np.zeros(6, dtype=int)), jr605.fk(np.zeros(6)), atol=0)
    # the result equals Pinocchio's own, so the check changed nothing
    pin.forwardKinematics(jr605.model, jr605.data, q)
    np.testing.assert_allclose(T, pin.updateFramePlacement(jr605.model, jr605.data,
                                                           jr605.tool_frame_id).homogeneous)


def test_check_inputs_flag_lets_non_finite_through(jr605, q):
    r = jr605.with_changes()
    r.check_inputs = False
    out = r.inverse_dynamics(q, q * 0, np.full(6, np.nan))
    assert np.all(np.isnan(out))
    with pytest.raises(ConfigError):        # shapes are checked whatever the flag
        r.fk(np.zeros((6, 1)))
    assert jr605.check_inputs is True       # the flag is per robot


@pytest.mark.parametrize("frame", [None, 0, "flange", "tool", "dh3"])
def test_valid_frames(jr605, q, frame):
    assert np.all(np.isfinite(jr605.fk(q, frame=frame)))


def test_frame_ids_pinocchio_does_not_check(jr605, q):
    n = len(jr605.model.frames)
    jr605.fk(q, frame=n - 1)
    for bad in (n, n + 1, 10**6, 2**70, -1, -(2**63), np.int64(n), True, 1.5, "nope", [1]):
        with pytest.raises(ConfigError, match=r"^jr605: frame = "):
            jr605.fk(q, frame=bad)
        with pytest.raises(ConfigError, match=r"^jr605: frame = "):
            jr605.jacobian(q, frame=bad)


def test_frame_past_the_end_does_not_crash_a_process():
    code = ("import numpy as np, adrcarm\nr = adrcarm.load_robot('jr605')\n"
            "for f in (len(r.model.frames), 10**6, -1):\n"
            "    try:\n        r.fk(r.q_home, frame=f)\n    except adrcarm.ConfigError:\n"
            "        pass\nprint('alive')\n")
    cp = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert cp.returncode == 0 and cp.stdout.strip() == "alive", cp.stderr


def test_ik_refuses_what_is_not_a_pose(jr605, q):
    T = jr605.fk(q)
    np.testing.assert_allclose(jr605.fk(jr605.ik(T)), T, atol=1e-9)   # round trip still works
    P = T.copy()
    P[3] = [0, 0, 1e-3, 1]
    with pytest.raises(KinematicsError, match=r"bottom row = \[0.0, 0.0, 0.001, 1.0\]: \[0, 0, 0, 1\]"):
        jr605.ik(P)
    S = T.copy()
    S[:3, :3] *= 2.0
    with pytest.raises(KinematicsError, match="orthonormal rotation with det"):
        jr605.ik(S)
    M = T.copy()
    M[:3, 0] *= -1      # a reflection: orthonormal, det -1
    with pytest.raises(KinematicsError, match="det = -1"):
        jr605.ik_all(M)
    for bad in (np.eye(3), np.full((4, 4), np.nan), T + 0j, "T"):
        with pytest.raises(KinematicsError):
            jr605.ik(bad)
    with pytest.raises(ConfigError, match="seed"):
        jr605.ik(T, seed=np.full(6, np.nan))


@pytest.mark.parametrize("kw, match", [
    (dict(mass_scale=np.inf), "mass_scale = inf"), (dict(mass_scale=np.nan), "mass_scale = nan"),
    (dict(mass_scale="x"), "mass_scale = 'x'"), (dict(mass_scale=np.ones(5)), "mass_scale = \\[1.0"),
    (dict(mass_scale=-1.0), "mass_scale = -1.0"), (dict(inertia_scale=np.nan), "inertia_scale"),
    (dict(friction_scale=[1, 2]), "friction_scale"), (dict(J_m_scale=None), "J_m_scale"),
    (dict(payload_mass=np.nan), "payload_mass = nan"), (dict(payload_mass="3"), "payload_mass"),
    (dict(payload_mass=1e6), "payload_mass = 1000000.0: a value in \\[0, 1e\\+04\\] kg"),
    (dict(mass_scale=1e30), "mass_scale\\[1\\] = 1e\\+30: a factor that keeps link 2's mass"),
    (dict(inertia_scale=1e300), "inertia_scale"),
    (dict(payload_com=[0, 0]), "payload_com"), (dict(payload_com=[0, 0, np.inf]), "payload_com"),
])
def test_with_changes_refuses(jr605, kw, match):
    with pytest.raises(ConfigError, match=match):
        jr605.with_changes(**kw)


def test_with_changes_warns_on_unusual_payload(jr605):
    with pytest.warns(PlausibilityWarning, match="payload_mass = 3000.0: unusual"):
        r = jr605.with_changes(payload_mass=3000.0)
    assert r.payload.mass == 3000.0


def test_cost_of_the_checks_per_call(jr605, q):
    """The check adds one sum and three attribute tests per argument: measured here
    against the same call with ``check_inputs = False`` (minima of interleaved repeats: the
    machine is shared, and the minimum is the cost without interference;
    benchmarks/bench_input_checks.py prints medians too)."""
    r = jr605.with_changes()
    reps, number = 15, 2000
    on, off = [], []
    for _ in range(reps):
        r.check_inputs = True
        on.append(timeit.timeit(lambda: r.fk(q), number=number) / number)
        r.check_inputs = False
        off.append(timeit.timeit(lambda: r.fk(q), number=number) / number)
    added = float(np.min(on) - np.min(off))
    print(f"\nfk: {np.min(off) * 1e6:.2f} us unchecked, +{added * 1e6:.2f} us for the "
          f"finiteness check")
    # generous bound for a shared machine: the finiteness test is a single sum of six floats
    assert added < 5e-6


def test_a_drive_file_for_a_toml_robot_is_refused(tmp_path):
    from adrcarm import load_robot

    with pytest.raises(ConfigError, match="drives = 'x.drives.toml': no drive file: a TOML robot"):
        load_robot("jr605", drives="x.drives.toml")


def test_the_sum_test_refuses_exactly_the_non_finite(jr605):
    # NaN or inf anywhere makes the sum non-finite; finite entries pass unless their sum
    # overflows (|x| near 1e308 / n), and no warning is raised either way
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        jr605.gravity(np.full(6, 1e300))
        for bad in (np.nan, np.inf, -np.inf):
            a = np.full(6, 1e300)
            a[4] = bad
            with pytest.raises(ConfigError, match="entry 5"):
                jr605.gravity(a)
        a = np.array([np.inf, -np.inf, 0, 0, 0, 0])     # inf - inf: nan, still refused
        with pytest.raises(ConfigError, match="entry 1 is inf"):
            jr605.gravity(a)
