"""``adrcarm run``'s summary.md: the paper's number beside ours, the stability flag first."""

import dataclasses

from adrcarm.experiments import Experiment
from adrcarm.experiments.report import run_summary
from adrcarm.scenario import Metrics, RunOutcome


def _outcome(spec, cart_max_mm: float) -> RunOutcome:
    m = dataclasses.replace(Metrics.failed(6), cartesian_max_error_mm=cart_max_mm, cartesian_rms_error_mm=0.01,
                            joint_max_error_rad=(1e-4,) * 6)
    return RunOutcome(key="k", controller=spec.controller.name, status="ok", diagnosis=None, metrics=m,
                      wall_time_s=0.0, spec=spec)


def test_the_paper_s_number_stands_beside_ours_and_the_unstable_loop_is_flagged_first():
    adrc, pi = Experiment(controller="adrc").spec(), Experiment(controller="pi").spec()
    js, md = run_summary([("adrc", _outcome(adrc, 0.0123)), ("pi", _outcome(pi, 0.456))], "adrcarm run circle")
    lines = md.splitlines()
    # the paper preset: Table 2's ADRC linearly stable, limit-cycling at rest on three joints
    assert lines[0].startswith("**WARNING: ADRC on the paper plant is limit-cycling at rest on joints 2-3, 5")
    assert "| adrc | ok | 0.0123 | 0.015 |" in md          # Fig. 10: "up to 0.015 mm"
    assert "| pi | ok | 0.4560 | 0.3 |" in md              # Fig. 11: "0.3 mm"
    assert js["paper_beside_ours"]["pi"]["joint_max_error_rad_2"]["paper"] == 0.005
    assert js["stability"][0]["flagged"] and js["warning"] == lines[0].strip("*")
    joints = js["stability"][0]["joints"]
    assert all(j["spectral_radius"] < 1 and j["hold_ripple_A"] > j["ripple_limit_A"] for j in joints)
    assert [j["limit_cycling"] for j in joints] == [not j["noise_ripple"] for j in joints]
    assert [j["joint"] for j in joints if j["limit_cycling"]] == [2, 3, 5]
    assert "| ADRC on the paper plant | 1 |" in md and "| noise ripple |" in md


def test_no_paper_number_off_the_paper_s_experiment_and_no_flag_on_a_stable_loop():
    spec = Experiment(controller="adrc-leso", plant="rigid", w=8.0).spec()
    js, md = run_summary([("leso", _outcome(spec, 0.002))], "t")
    assert md.startswith("# t") and js["warning"] is None and js["paper_beside_ours"] == {}
    assert "| leso | ok | 0.0020 |  |" in md
