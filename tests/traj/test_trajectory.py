"""Cartesian trajectories: the paper's circle at w, cycles with dwell, lines with orientation."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from adrcarm.errors import ConfigError, TrajectoryError
from adrcarm.traj import (PAPER_A, PAPER_CENTRE, concatenate, line_trajectory, paper_circle)


@pytest.mark.parametrize("w", [2.0, 8.0])
def test_circle_speed_angle_and_rest(w):
    tr = paper_circle(w, dt=1e-3)
    r = 0.02
    speed = np.linalg.norm(tr.v, axis=1)
    (m,) = tr.moves
    prof = m.profile
    t0 = m.k0 * tr.dt
    cruise = (tr.t > t0 + prof.ramp_time + 1e-9) & (tr.t < t0 + prof.ramp_time + prof.cruise_time)
    assert cruise.sum() > 10
    assert np.allclose(speed[cruise], w * r, rtol=1e-12)
    # rest at both ends, back at A
    assert np.allclose(tr.x[0], PAPER_A) and np.allclose(tr.x[-1], PAPER_A, atol=1e-15)
    assert speed[0] == 0 and speed[-1] == 0
    assert np.allclose(np.linalg.norm(tr.a[[0, -1]], axis=1), 0)
    # total angle swept about the centre, unwrapped: -2 pi (clockwise about +z)
    d = tr.x - PAPER_CENTRE
    ang = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    assert ang[-1] - ang[0] == pytest.approx(-2 * math.pi, abs=1e-12)
    assert np.all(np.diff(ang) <= 1e-15)
    # v and a consistent with x
    assert np.allclose(np.gradient(tr.x, tr.dt, axis=0)[1:-1], tr.v[1:-1], atol=1e-6 * w)
    assert np.allclose(np.gradient(tr.v, tr.dt, axis=0)[1:-1], tr.a[1:-1], atol=1e-3 * w**2)
    # stays on the circle, in the plane z = 331 mm
    assert np.allclose(np.linalg.norm(d, axis=1), r, atol=1e-15)
    assert np.allclose(tr.x[:, 2], 0.331)
    assert tr.first_ramp_end == pytest.approx(t0 + prof.ramp_time)


def test_cycles_with_dwell_and_stop_indices():
    tr = paper_circle(4.0, cycles=3, dwell=0.3, hold_before=0.1, hold_after=0.2, dt=1e-3)
    assert len(tr.moves) == 3
    times = tr.move_times
    gaps = times[1:, 0] - times[:-1, 1]
    assert np.all(gaps >= 0.3 - 1e-9) and np.all(gaps < 0.3 + tr.dt + 1e-9)
    assert times[0, 0] == pytest.approx(0.1)
    si = tr.stop_indices
    assert len(si) == 3 and si[-1] == len(tr) - 1
    assert np.allclose(tr.x[si], PAPER_A, atol=1e-15)
    assert np.all(np.linalg.norm(tr.v[si], axis=1) == 0)
    assert np.allclose(tr.t[si[:2] + 1], times[1:, 0])  # measured just before the next start


def test_line_with_orientation_change():
    R0 = np.eye(3)
    R1 = Rotation.from_rotvec([0, 0, 0.5]).as_matrix()
    tr = line_trajectory([0, 0, 0], [0.1, 0, 0], 0.05, R0=R0, R1=R1, dt=1e-3, hold_after=0.1)
    assert np.allclose(tr.R[0], R0) and np.allclose(tr.R[-1], R1)
    # angular velocity consistent with R: w = vee(Rdot R^T)
    Rd = np.gradient(tr.R, tr.dt, axis=0)
    W = np.einsum("nij,nkj->nik", Rd, tr.R)
    w_num = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
    assert np.allclose(w_num[1:-1], tr.w[1:-1], atol=1e-5)
    assert np.allclose(np.gradient(tr.w, tr.dt, axis=0)[1:-1], tr.alpha[1:-1], atol=1e-3)
    assert np.abs(tr.w[:, 2]).max() > 0.1


def test_concatenate():
    a = line_trajectory([0, 0, 0], [0.1, 0, 0], 0.05, dt=1e-3)
    b = line_trajectory([0.1, 0, 0], [0.1, 0.1, 0], 0.05, dt=1e-3)
    ab = concatenate([a, b])
    assert len(ab) == len(a) + len(b) - 1
    assert np.allclose(ab.x[-1], [0.1, 0.1, 0]) and len(ab.moves) == 2
    with pytest.raises(TrajectoryError, match="starts"):
        concatenate([a, a])


def test_bad_arguments():
    with pytest.raises(ConfigError, match="w"):
        paper_circle(0.0)
    with pytest.raises(ConfigError, match="cycles"):
        paper_circle(2.0, cycles=0)
    with pytest.raises(ConfigError, match="dt"):
        paper_circle(2.0, dt=-1)


def test_circle_speed_the_profile_would_lower_is_refused():
    from adrcarm.errors import ConfigError
    from adrcarm.traj import PAPER_RAMP_TIME

    # one revolution of 2 pi r with two ramps of Ta reaches at most w = 2 pi / Ta
    w_max = 2 * np.pi / PAPER_RAMP_TIME
    paper_circle(0.999 * w_max, dt=1e-3)
    with pytest.raises(ConfigError, match=rf"w = 1000000000.0: .*at most {w_max:.4g} rad/s"):
        paper_circle(1e9)


@pytest.mark.parametrize("call, key", [
    (lambda: paper_circle(1e-300), "w"), (lambda: paper_circle(2.0, cycles=10**9), "cycles"),
    (lambda: paper_circle(2.0, dwell=1e300, cycles=2), "dwell"),
    (lambda: paper_circle(2.0, hold_after=1e9), "hold_after"),
])
def test_max_duration_is_refused_before_allocating(call, key):
    import tracemalloc

    from adrcarm.errors import ConfigError
    from adrcarm.traj.trajectory import MAX_SAMPLES

    tracemalloc.start()
    with pytest.raises(ConfigError, match=f"{key} = .*MAX_SAMPLES"):
        call()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 10e6          # refused from the durations alone, nothing of 3e6 samples built
    assert MAX_SAMPLES * 2e-4 == pytest.approx(600.0)


def test_unsampled_ramp_is_refused():
    from adrcarm.errors import ConfigError

    with pytest.raises(ConfigError, match="ramp_time = 1e-300: a speed ramp of at least two samples"):
        paper_circle(2.0, ramp_time=1e-300)


def test_check_duration():
    from adrcarm.errors import ConfigError
    from adrcarm.traj.trajectory import MAX_SAMPLES, check_duration

    assert check_duration(1.0, 2e-4) == 5001
    assert check_duration(MAX_SAMPLES * 2e-4, 2e-4) == MAX_SAMPLES + 1
    for bad in (1e300, float("nan"), -1.0, "x"):
        with pytest.raises(ConfigError, match="duration = "):
            check_duration(bad, 2e-4)
