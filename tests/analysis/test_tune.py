"""Tuned gains meet their targets on the model and in simulation; unmeetable targets are refused."""

from __future__ import annotations

import glob
import math
import site
import warnings
from pathlib import Path

import numpy as np
import pytest

import adrcarm
from adrcarm.analysis.tune import TuneTargets, TuningError, check_tuning, tune, tuned_toml
from adrcarm.control import CascadeADRC, load_controller_config
from adrcarm.plant import Plant, PlantConfig, SensorConfig
from adrcarm.sim import SimOptions, simulate
from adrcarm.traj import JointReference

warnings.filterwarnings("ignore", message=".*Nyquist.*")

DRIVES = Path(__file__).parents[1] / "robot" / "data" / "ur5.drives.toml"


def _ur5_urdf():
    for sp in site.getsitepackages():
        hits = glob.glob(f"{sp}/cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")
        if hits:
            return hits[0]
    return None


@pytest.fixture(scope="module")
def ur5():
    p = _ur5_urdf()
    if p is None:
        pytest.skip("example-robot-data (UR5 URDF) not installed")
    return adrcarm.load_robot(p, drives=DRIVES)


OPTS = {"elastic": None, "current_loop": True, "friction": True, "delay_ticks": 1}
JOINTS = (1, 4)          # a heavy shoulder and a light wrist keep the test short


@pytest.fixture(scope="module")
def ur5_tuning(ur5, tmp_path_factory):
    targets = TuneTargets(n_poses=8)
    tu = tune(robot=ur5, nominal=ur5, plant_options=OPTS, targets=targets, kinds=("adrc",), joints=JOINTS)
    path = tmp_path_factory.mktemp("tune") / "tuned.toml"
    path.write_text(tuned_toml(_full(tu, ur5)))
    return tu, path


def _full(tu, robot):
    """Fill the joints not tuned with the defaults so the TOML has a value for every joint."""
    from adrcarm.analysis.tune import JointTuning
    from adrcarm.analysis.analyze import controller_config

    cfg = controller_config("adrc-leso", None, robot.n)
    done = {x.joint: x for x in tu.joints}
    rows = []
    for j in range(1, robot.n + 1):
        if j in done:
            rows.append(done[j])
        else:
            x = tu.joints[0]
            rows.append(JointTuning(j, "adrc", float(cfg.beta2[j - 1]), float(cfg.omega_o2[j - 1]),
                                    float(cfg.beta1[j - 1]), float(cfg.omega_o1[j - 1]), x.velocity_margins,
                                    x.position_margins, x.loop_margins, x.worst_pose, "", ""))
    tu2 = type(tu)(tu.robot, tu.targets, rows, tu.poses, tu.wall_time_s)
    return tu2


def test_ur5_tuned_gains_meet_their_margins_on_the_model(ur5, ur5_tuning):
    tu, path = ur5_tuning
    cfg = load_controller_config(path, "adrc", n=ur5.n)        # what `adrcarm run --config` loads
    assert cfg.eso == "linear_exact"
    checks = check_tuning(ur5, ur5, tu, path, OPTS, kinds=("adrc",))
    t = tu.targets
    for j in JOINTS:
        c = checks[("adrc", j + 1)]
        assert c["ok"], c["why"]
        for m in (c["velocity"], c["position"], c["loop"]):
            assert m.phase_margin_deg >= t.pm_deg - 1e-6
            assert m.gain_margin_db >= t.gm_db - 1e-6
        assert c["loop"].peak_sensitivity_db <= t.s_max_db + 1e-6
        x = [r for r in tu.joints if r.joint == j + 1][0]
        assert 0 < x.beta1 * 2e-3 <= t.h_omega_max + 1e-9       # sampling limits
        assert 0 < x.beta2 * 2e-4 <= t.h_omega_max + 1e-9
        assert x.velocity_margins.crossover_rad_s <= 6283.2 / t.current_ratio


def test_ur5_tuned_gains_in_simulation_no_divergence_overshoot_within_the_margin_bound(ur5, ur5_tuning):
    """A small position step on each tuned joint, the arm holding elsewhere. Bound: a loop with
    phase margin PM behaves at worst like the standard second-order loop with damping
    zeta = PM / 100 (the classical rule, PM in degrees, valid below 70 deg), whose overshoot is
    exp(-pi zeta / sqrt(1 - zeta^2)): 20.5 % at 45 deg."""
    tu, path = ur5_tuning
    cfg = load_controller_config(path, "adrc", n=ur5.n)
    zeta = tu.targets.pm_deg / 100.0
    bound = math.exp(-math.pi * zeta / math.sqrt(1 - zeta * zeta))
    for j in JOINTS:
        ref = JointReference.hold(ur5.q_home, 1.0, 2e-4)
        q = ref.q.copy()
        step = 0.002
        q[int(0.1 / 2e-4):, j] += step
        ref = JointReference(t=ref.t, q=q, qd=ref.qd, qdd=ref.qdd)
        plant = Plant(ur5, PlantConfig(sensors=SensorConfig(quantize=False), command_delay_ticks=1,
                                       friction=False))
        res = simulate(plant, CascadeADRC(cfg, ur5, ref), ref, options=SimOptions(dt=2e-4))
        y = res["y_motor"][:, j] / ur5.drives.eta[j] - ur5.q_home[j]
        assert np.all(np.isfinite(y))
        over = (y.max() - step) / step
        assert over <= bound, (j, over, bound)
        assert abs(y[-1] - step) < 0.05 * step         # settled on the step


def test_unmeetable_target_names_the_joint_and_the_binding_limit(ur5):
    with pytest.raises(TuningError) as exc:
        tune(robot=ur5, nominal=ur5, plant_options=OPTS, targets=TuneTargets(pm_deg=89.0, n_poses=2),
             kinds=("adrc",), joints=(1,))
    msg = str(exc.value)
    # the velocity loop slowed to its PM target caps beta1 by the cascade rule, and no beta1 below
    # that cap closes the whole loop: the message names the cap, the velocity loop's bandwidth and
    # the unmet phase margin above it
    assert "joint 2" in msg and "phase margin" in msg and "< 89 deg" in msg
    assert "cascade rule beta1 <= beta2 / zeta" in msg and "sampling limit" not in msg
    assert exc.value.joint == 2


def test_the_tuned_pi_keeps_the_cascade_rule_its_loader_checks():
    """The UR5's PI shoulder (joint 2, at q_home alone): the margins alone would take beta1 above
    the velocity loop's true bandwidth beta3 / zeta, which control.rules refuses on load; the tuned
    beta1 stays within it."""
    from adrcarm.control.config import load_controller_config as load
    from adrcarm.experiments import arm_models

    from adrcarm import load_robot

    # the UR5 file's arm (no extra motor inertia, its own friction and damping) with a whole tick
    # of computation delay: the plant on which the margins alone push beta1 past the rule
    _, nominal, opts = arm_models("ur5", "paper")
    true, opts = load_robot("ur5"), dict(opts, delay_ticks=1.0)
    tu = tune(true, TuneTargets(n_poses=0), kinds=("pi",), joints=(1,), nominal=nominal, plant_options=opts)
    x, = tu.joints
    zeta = load(None, "pi", n=6).zeta[1]
    assert tu.zeta["pi"][1] == zeta
    assert x.beta1 <= x.beta2 / zeta, (x.beta1, x.beta2, zeta)
    assert "cascade rule" in x.binding_position
    # the loader (its rules) accepts the joint as tuned_toml writes it, the other joints at Table 2
    cfg = load(None, "pi", n=6, table={"b0_inertia": "rotor+link", "beta1": [400, float(f"{x.beta1:.6g}"), 350, 250,
                                                                              200, 200],
                                       "beta3": [4000, float(f"{x.beta2:.6g}"), 4000, 4000, 4000, 4000]})
    assert cfg.beta1[1] == pytest.approx(x.beta1, rel=1e-5)
