"""adrcarm tune --kind: the linear filter, the search, the verification before anything is written.

The simulations are replaced by an analytic score where the test is about the search or the
verification (the linear checks stay real); each test checks q_home alone (``n_poses = 0``)."""

from __future__ import annotations

import math

import pytest

from adrcarm.analysis.tune import TuneTargets
from adrcarm.experiments import tuning as T

DELAY = (("plant.command_delay_ticks", 0.25),)
TARGETS = TuneTargets(n_poses=0)
#: the paper plant at tau_c = 0.25 tick with its unknowns at the robot file's values (no extra
#: inertia, the file's gear damping and friction)
FILE_UNKNOWNS = DELAY + (("plant.extra_inertia_ratio", 0.0), ("plant.gear_damping_scale", 1.0),
                         ("plant.friction_scale", 1.0))
#: industrial knobs that meet PM >= 45, GM >= 6 dB, |S| <= 6 dB on FILE_UNKNOWNS (a tuning
#: result: kv = 1334 1/s, kp = 370 ... 185 1/s, ti = 10.8 ms, worst PM 48 deg)
STABLE = {"velocity": 0.667, "position": 1.387, "integral": 1.44, "lowpass_hz": 0.0}


def _check(plant, kind, x):
    base = T._config(kind, {"lowpass_hz": [0.0] * 6})
    return T.check_channels_of(plant, kind, T.gains_of(kind, base, x), TARGETS)


def test_linear_filter_rejects_table2_at_one_tick_and_keeps_a_stable_cascade():
    # Table 2 on the elastic arm with a whole tick of command delay: its loops are far inside the
    # margins (PM ~ 1 deg already at a quarter tick); the filter must reject it without simulating
    bad = _check(T.TunePlant(overrides=(("plant.command_delay_ticks", 1),)), "adrc", T.default_x("adrc"))
    assert not bad.ok
    assert bad.phase_margin_deg < 45.0 or not bad.rho < 1.0
    good = _check(T.TunePlant(overrides=FILE_UNKNOWNS), "industrial", STABLE)
    assert good.ok, good.why
    assert good.rho < 1.0 and good.phase_margin_deg >= 45.0 and good.gain_margin_db >= 6.0
    assert good.s_below_db <= 6.0 and good.s_above_db <= 6.0


def test_pareto_front_by_hand():
    pts = [(50, 1.0), (60, 2.0), (40, 0.5), (45, 1.5), (60, 3.0), (math.nan, 0.1)]
    assert T.pareto_front(pts).tolist() == [True, True, True, False, False, False]


def _fake_rows(self, kind, gains_list, w):
    """An analytic score: the error is smallest at kv = 1500 1/s and rises on either side."""
    out = []
    for g in gains_list:
        kv = g["kv"][0]
        mx = 0.001 * (1.0 + math.log(kv / 1500.0) ** 2)
        out.append([{"status": "ok", "cartesian_max_error_mm": mx, "cartesian_rms_error_mm": mx / 5,
                     "peak_current_A_1": 1.0} for _ in self.seeds])
    return out


def _fake_path(self, kind, gains_list):
    """The ISO path's part of the score: nothing (the circle decides)."""
    return [(0.0, "") for _ in gains_list]


@pytest.fixture
def fake_sim(monkeypatch):
    monkeypatch.setattr(T._Simulator, "rows", _fake_rows)
    monkeypatch.setattr(T._Simulator, "path", _fake_path)
    monkeypatch.setattr(T, "hold_check", lambda *a, **k: None)


def test_search_improves_on_its_first_feasible_candidate(fake_sim):
    r = T.tune_kind("industrial", T.TunePlant(overrides=DELAY), TARGETS, budget=6, seeds=(0,), batch=2)
    sims = [c for c in r.candidates if c.simulated]
    assert len(sims) <= 6 and all(c.check.ok for c in sims)    # nothing outside the margins simulated
    assert r.best.check.ok and r.best.verified == "passed"
    assert r.best.max_mm < sims[0].max_mm
    assert r.best.max_mm == min(c.max_mm for c in sims)


def test_the_iso_path_test_joins_the_score(fake_sim, monkeypatch):
    """The circle prefers kv = 1500 1/s; a path test that penalises the larger kv moves the
    choice to a smaller one, the score is the circle's max error plus the path's part, and the
    sampler's best is the best score, not the best circle."""
    circle_only = T.tune_kind("industrial", T.TunePlant(overrides=DELAY), TARGETS, budget=6, seeds=(0,), batch=2)

    def path(self, kind, gains_list):
        return [(0.004 * max(0.0, math.log(g["kv"][0] / 700.0)), "") for g in gains_list]

    monkeypatch.setattr(T._Simulator, "path", path)
    r = T.tune_kind("industrial", T.TunePlant(overrides=DELAY), TARGETS, budget=6, seeds=(0,), batch=2)
    sims = [c for c in r.candidates if c.simulated]
    assert all(c.score == pytest.approx(c.max_mm + c.path_mm) for c in sims)
    assert r.best.score == min(c.score for c in sims if c.check.ok)
    assert r.best.gains["kv"][0] < circle_only.best.gains["kv"][0]
    # a candidate whose path test fails is never chosen
    monkeypatch.setattr(T._Simulator, "path", lambda self, kind, gl: [(math.inf, "iso-path: diverged: x")] * len(gl))
    with pytest.raises(T.TuneFailed):
        T.tune_kind("industrial", T.TunePlant(overrides=DELAY), TARGETS, budget=2, seeds=(0,), batch=2)


def test_a_candidate_that_limit_cycles_is_never_written(fake_sim, monkeypatch, tmp_path):
    from adrcarm.cli import main

    tried = []

    def rigged(plant, kind, gains, seed):     # the best candidate "limit-cycles", the next passes
        tried.append(gains["kv"][0])
        return "limit-cycling at rest on joint 2" if len(tried) == 1 else None

    monkeypatch.setattr(T, "hold_check", rigged)
    r = T.tune_kind("industrial", T.TunePlant(overrides=DELAY), TARGETS, budget=4, seeds=(0,), batch=2)
    assert len(tried) == 2 and r.best.gains["kv"][0] == tried[1]
    first = next(c for c in r.candidates if c.verified.startswith("hold test"))
    assert first.max_mm <= r.best.max_mm

    # every candidate limit-cycles: TuneFailed, --out as it was
    monkeypatch.setattr(T, "hold_check", lambda *a, **k: "limit-cycling at rest on joint 2")
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("previous run")
    code = main(["tune", "--kind", "industrial", "--budget", "2", "--seeds", "1", "--poses", "0", "--workers", "0",
                 "--set", "plant.command_delay_ticks=0.25", "--out", str(out)])
    assert code == 2
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    # the failure names what stopped the most accurate candidate
    with pytest.raises(T.TuneFailed, match=r"each failed the verification \(the most accurate, .* mm: hold test: "
                                           r"limit-cycling at rest on joint 2\)"):
        T.tune_kind("industrial", T.TunePlant(overrides=DELAY), TARGETS, budget=2, seeds=(0,), batch=2)
    assert (out / "keep.txt").read_text() == "previous run"


def test_written_gains_load_as_the_kind(fake_sim, tmp_path):
    from adrcarm.cli import main
    from adrcarm.control import load_controller_config

    out = tmp_path / "out"
    code = main(["tune", "--kind", "industrial", "--budget", "2", "--seeds", "1", "--poses", "0", "--workers", "0",
                 "--set", "plant.command_delay_ticks=0.25", "--out", str(out)])
    assert code == 0
    cfg = load_controller_config(out / "tuned.toml", "industrial", n=6)
    assert (out / "pareto.png").is_file() and (out / "candidates-industrial.csv").is_file()
    assert cfg.kv[0] > 0


def test_bad_set_is_a_config_error(tmp_path):
    from adrcarm.cli import main

    assert main(["tune", "--kind", "industrial", "--set", "plant.no_such_key=1", "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()


def test_joint_frontier_settings_meet_the_margins_when_checked_alone_and_together():
    # each joint's settings, found on its own channels, checked again independently: joint j's
    # knobs in an otherwise default table on every channel; and the arm built of one setting per
    # joint (different joints, different knobs) meets the margins on every channel at once
    from adrcarm.analysis.tune import check_channels

    plant = T.TunePlant(overrides=DELAY)
    kind = "pi+ff"
    chans = T._channels(plant, kind, TARGETS)
    base = T._config(kind, {"lowpass_hz": [0.0] * 6})
    fronts = {j: T.joint_frontier(kind, [c for c in chans if c[0] == j], TARGETS, j, trials=12) for j in (1, 2)}
    for j, pts in fronts.items():
        ok = [p for p in pts if p.check.ok]
        assert ok, f"joint {j}: no setting met the margins"
        for p in ok[:3]:
            x = {k: [p.x[k] if i == j - 1 else d for i in range(6)] for k, d in T.default_x(kind).items()}
            cfg = T._config(kind, T.gains_of(kind, base, x))
            c = check_channels(kind, cfg, [ch for ch in chans if ch[0] == j], TARGETS, stop_at_first=False)
            assert c.ok, c.why
            assert c.phase_margin_deg >= TARGETS.pm_deg and c.gain_margin_db >= TARGETS.gm_db
    # joints 1 and 2 each at a setting of its own (joints 3-6 at their defaults), checked together:
    # joint 1 at its chosen one, joint 2 at its feasible setting of the most different velocity scale
    p1 = T._select(fronts, TARGETS.pm_deg, 0.0)[0]
    p2 = max((p for p in fronts[2] if p.check.ok), key=lambda p: abs(math.log(p.x["velocity"] / p1.x["velocity"])))
    x = {k: [p1.x[k], p2.x[k]] + [d] * 4 for k, d in T.default_x(kind).items()}
    assert x["velocity"][0] != x["velocity"][1]       # per-joint values, not one factor
    cfg = T._config(kind, T.gains_of(kind, base, x))
    c12 = check_channels(kind, cfg, [ch for ch in chans if ch[0] in (1, 2)], TARGETS, stop_at_first=False)
    assert c12.ok, c12.why


def test_per_joint_gains_round_trip_through_the_written_toml(tmp_path):
    import numpy as np

    from adrcarm.control import load_controller_config

    for kind in ("adrc", "industrial"):
        base = T._config(kind, {"lowpass_hz": [0.0] * 6})
        x = {k: [0.2 + 0.1 * i + 0.01 * n for i in range(6)] for n, (k, _, _) in enumerate(T.KNOBS[kind])}
        x["lowpass_hz"] = [0.0, 300.0, 0.0, 800.0, 1200.0, 0.0]
        g = T.gains_of(kind, base, x)
        p = tmp_path / f"{kind}.toml"
        p.write_text(T.tuned_table(kind, g))
        cfg = load_controller_config(p, kind, n=6)
        for key, want in g.items():
            np.testing.assert_allclose(np.asarray(getattr(cfg, key), float), want, rtol=1e-5)
        # and the gains are the defaults times the per-joint factors (the velocity gain by hand)
        vkey = "beta2" if kind == "adrc" else "kv"
        np.testing.assert_allclose(getattr(cfg, vkey), np.asarray(getattr(base, vkey)) * x["velocity"], rtol=1e-5)


def test_a_candidate_failing_its_full_check_is_never_returned(fake_sim, monkeypatch):
    from adrcarm.analysis.tune import ChannelCheck

    real = T.check_channels_of
    calls = []

    def rigged(plant, kind, gains, targets):     # the reference's check is real; every candidate's fails
        if gains is None or not calls:
            calls.append(1)
            return real(plant, kind, gains, targets)
        return ChannelCheck(False, "joint 1: phase margin 10.0 < 45 deg", 0.9, 10.0, 1.0, 1.0, 1.0, 1)

    monkeypatch.setattr(T, "check_channels_of", rigged)
    with pytest.raises(T.TuneFailed):
        T.tune_kind("industrial", T.TunePlant(overrides=DELAY), TARGETS, budget=2, seeds=(0,), batch=2)


def test_the_notch_knobs_set_the_first_notch_of_their_joint_only():
    from adrcarm.control.config import current_filter

    base = T._config("industrial", {"lowpass_hz": [0.0] * 6})
    x = T.default_x("industrial") | {"notch_hz": [40.0, 0, 0, 0, 0, 0], "notch_depth": [0.1, 1, 1, 1, 1, 1],
                                     "notch_width": [20.0, 1, 1, 1, 1, 1]}
    g = T.gains_of("industrial", base, x)
    assert g["notch1_hz"] == [40.0, 0, 0, 0, 0, 0]
    assert g["notch1_depth"][0] == 0.1 and g["notch1_width"][0] == 20.0
    # off, a joint keeps the defaults' depth and width (which the loader checks even then)
    assert g["notch1_depth"][1:] == [float(base.notch1_depth[1])] * 5
    on, coef = current_filter(T._config("industrial", g))
    assert on
    # the notch's biquad at its centre: the depth, at 0 Hz: 1 (a hand check of the filter the search set)
    import numpy as np
    b, a = coef[0, 1, :3], np.r_[1.0, coef[0, 1, 3:]]
    z = np.exp(1j * 2 * np.pi * 40.0 * base.h2)
    assert abs(np.polyval(b[::-1], 1 / z) / np.polyval(a[::-1], 1 / z)) == pytest.approx(0.1, rel=0.05)
    assert abs(b.sum() / a.sum()) == pytest.approx(1.0, rel=1e-9)
    assert T.default_x("industrial")["notch_hz"] == 0.0
