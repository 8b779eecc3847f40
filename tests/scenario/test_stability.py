"""A run's loop checked before its errors are reported: rho, margins and the hold test."""

import dataclasses

import numpy as np
import pytest

from adrcarm.analysis.analyze import analyze_joint
from adrcarm.analysis.models import b0_of, joint_plant
from adrcarm.control import kinds
from adrcarm.experiments import Experiment
from adrcarm.scenario.run import nominal_robot, plant_options, trajectory, true_robot
from adrcarm.scenario.stability import RIPPLE_LIMIT, joint_list, loop_stability, warning_line


def test_joint_list_in_words():
    assert joint_list((1, 2, 3, 4, 5, 6)) == "joints 1-6"
    assert joint_list((5, 1, 2, 4)) == "joints 1-2, 4-5"
    assert joint_list((3,)) == "joint 3"


def test_the_ripple_limit_is_five_percent_of_the_rated_current_of_the_file():
    st = loop_stability(Experiment(controller="adrc-leso", plant="rigid").spec())
    # jr605.toml: rated torques 2.4, 2.4, 1.27, 0.64, 0.64, 0.32 N m over k_m, written to 3 digits
    rated = np.array([2.4, 2.4, 1.27, 0.64, 0.64, 0.32]) / np.array([0.354, 0.354, 0.283, 0.276, 0.276, 0.226])
    assert np.allclose([j.ripple_limit_A for j in st.joints], RIPPLE_LIMIT * rated, rtol=5e-3)


def test_table2_adrc_on_the_paper_plant_is_flagged_with_amperes_of_ripple():
    # the paper preset (tau_c = 0.69 dt): linearly stable on every joint, yet hunting at rest
    spec = Experiment(controller="adrc", plant="paper").spec()
    st = loop_stability(spec)
    assert st.flagged and st.unstable_joints == ()
    assert all(j.rho < 1 for j in st.joints)
    # without the sensor noise joints 2, 3 and 5 still ripple (hunting between encoder counts and
    # against friction): limit cycles; joints 1, 4 and 6 ripple above the limit only with the noise
    assert st.limit_cycling_joints == (2, 3, 5) and st.noise_ripple_joints == (1, 4, 6)
    assert max(j.hold_ripple_quiet_A for j in st.joints) > 0.2     # A: sustained without any noise
    assert all(j.hold_ripple_A > j.ripple_limit_A for j in st.joints)
    line = warning_line([("Table 2 ADRC", st)])
    assert line.startswith("WARNING: Table 2 ADRC is limit-cycling at rest on joints 2-3, 5 (current ripple "
                           "without sensor noise")
    assert st.noise_note().startswith("ripples at rest by its sensor noise on joints 1, 4, 6")
    # two whole ticks of computation delay on the same plant: linearly unstable as well
    late = dataclasses.replace(spec, plant=dataclasses.replace(spec.plant, command_delay_ticks=2))
    st = loop_stability(late)
    assert st.flagged and st.unstable_joints == (1, 2, 3, 4, 5, 6)
    assert max(j.rho for j in st.joints) > 1.5
    assert max(j.hold_ripple_A for j in st.joints) > 0.5
    line = warning_line([("Table 2 ADRC", st)])
    assert line.startswith("WARNING: Table 2 ADRC is linearly unstable on joints 1-6")


def test_a_stable_loop_passes_and_holds_still():
    st = loop_stability(Experiment(controller="adrc-leso", plant="rigid").spec())
    assert not st.flagged and st.problem() is None
    assert all(j.rho < 1 and j.hold_ripple_A < 1e-6 for j in st.joints)
    assert all(j.phase_margin_deg > 20 and j.gain_margin_db > 6 for j in st.joints)
    assert warning_line([("ADRC, linear ESO", st)]) is None


def test_rho_and_margins_are_analyze_s_at_the_start_pose():
    spec = Experiment(controller="pi", plant="paper").spec()
    st = loop_stability(spec)
    true, nominal = true_robot(spec), nominal_robot(spec.robot, spec.nominal)
    cfg = kinds.get("pi").load_config(spec.source, tick=spec.tick, n=true.n, table=spec.controller.gains_dict())
    q = trajectory(spec)[1].q[0]
    j = 2
    r = analyze_joint("pi", cfg, float(b0_of(cfg, nominal)[j]), joint_plant(true, j, q, h=spec.tick,
                                                                          **plant_options(spec.plant)))
    assert st.joints[j].rho == pytest.approx(r["spectral_radius"], rel=1e-12)
    assert st.joints[j].phase_margin_deg == pytest.approx(r["margins"]["phase_margin_deg"], abs=0.5)


def test_runs_that_differ_only_in_speed_share_one_check():
    a = loop_stability(Experiment(controller="pi+ff", plant="rigid", w=2.0).spec())
    b = loop_stability(Experiment(controller="pi+ff", plant="rigid", w=8.0).spec())
    assert a is b


def test_the_quiet_hold_is_the_same_hold_without_the_sensor_noise():
    """A plant without noise holds the same in both runs, and the quiet ripple of a noisy plant is
    that plant's hold with its encoder and current noise set to 0 (nothing else changed)."""
    from adrcarm.scenario.stability import hold_ripple, joint_channels, quiet_plant

    spec = Experiment(controller="pi", plant="paper").spec()
    spec = dataclasses.replace(spec, plant=dataclasses.replace(spec.plant, loads=()))
    st = loop_stability(spec)
    quiet = quiet_plant(spec.plant)
    assert quiet.encoder_noise == 0 and quiet.current_noise == 0 and spec.plant.encoder_noise > 0
    assert dataclasses.replace(quiet, encoder_noise=spec.plant.encoder_noise,
                               current_noise=spec.plant.current_noise) == spec.plant
    true, nominal, kind, cfg, q, _ = joint_channels(spec.robot, spec.plant, spec.nominal, spec.controller,
                                                    spec.source, spec.tick, st.pose_rad)
    r = hold_ripple(true, nominal, quiet, kind, cfg, q, spec.tick, spec.seed)
    assert np.array_equal(r, [j.hold_ripple_quiet_A for j in st.joints])
    # the paper's PI has no integral action: without noise and without the encoder's quantisation
    # it settles to a constant current at rest (what is left after 0.3 s is the end of the settling,
    # three orders below the limit), so what the quiet hold still sees is the counts'
    r0 = hold_ripple(true, nominal, dataclasses.replace(quiet, quantize=False), kind, cfg, q, spec.tick, spec.seed)
    assert np.all(r0 < 1e-3 * np.array([j.ripple_limit_A for j in st.joints])), r0
    assert st.limit_cycling_joints and all(st.joints[j - 1].hold_ripple_quiet_A > 0.1 for j in st.limit_cycling_joints)
