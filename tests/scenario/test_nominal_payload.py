"""The nominal payload follows the plant's unless set, and a resolved file keeps the reference."""

import tomllib

from adrcarm.experiments import Experiment
from adrcarm.scenario import dumps_scenario, load_scenario
from adrcarm.scenario.spec import model_error_beyond_preset, resolve


def test_show_keeps_the_plant_reference_and_an_edit_moves_the_model():
    text = dumps_scenario(load_scenario("ur5-circle"))
    d = tomllib.loads(text)
    assert d["nominal"]["payload_mass"] == "plant"
    d["plant"].setdefault("payload", {})["mass"] = 3.0          # what a user edits
    spec = resolve(d, "edited.toml").runs()[0]
    assert spec.plant.payload_mass == 3.0 and spec.nominal.payload_mass == 3.0
    assert tomllib.loads(dumps_scenario(resolve(d, "edited.toml")))["nominal"]["payload_mass"] == "plant"
    assert model_error_beyond_preset(spec.plant, spec.nominal) == []


def test_a_number_the_user_set_stays_and_is_reported():
    s = load_scenario("ur5-joint")                               # plant 3 kg, model the file's 1 kg
    assert tomllib.loads(dumps_scenario(s))["nominal"]["payload_mass"] == 1.0
    spec = s.runs()[0]
    assert spec.nominal.payload_mass == 1.0 and spec.plant.payload_mass == 3.0
    (msg,) = model_error_beyond_preset(spec.plant, spec.nominal)
    assert "1 kg" in msg and "3 kg" in msg


def test_the_paper_preset_s_own_model_error_is_not_beyond_it():
    spec = Experiment().spec()
    assert model_error_beyond_preset(spec.plant, spec.nominal) == []
    case = Experiment(model_mass_scale=0.7).spec()
    assert [m.split(" =")[0] for m in model_error_beyond_preset(case.plant, case.nominal)] == \
        ["nominal.mass_scale", "nominal.inertia_scale"]


def test_the_payload_case_keeps_the_robot_file_s_payload_in_the_model():
    spec = Experiment(payload_mass=5.0).spec()
    assert spec.plant.payload_mass == 5.0 and spec.nominal.payload_mass == 3.6


def test_a_wrong_payload_names_the_reference():
    import pytest

    from adrcarm.errors import ConfigError

    d = tomllib.loads(dumps_scenario(load_scenario("circle")))
    d["nominal"]["payload_mass"] = "plnt"
    with pytest.raises(ConfigError, match='"plant"'):
        resolve(d, "bad.toml")
