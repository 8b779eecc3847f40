"""Configuration: Table 2 defaults, validation with clear messages."""

import numpy as np
import pytest

from adrcarm.control import ADRCConfig, PIConfig, load_controller_config
from adrcarm.errors import ConfigError


def write(tmp_path, text):
    p = tmp_path / "ctrl.toml"
    p.write_text(text)
    return p


def test_defaults_are_table2_in_motor_units():
    c = load_controller_config(None, "adrc")
    assert isinstance(c, ADRCConfig)
    assert (c.h0, c.h1, c.h2) == pytest.approx((2e-4, 2e-3, 2e-4))
    np.testing.assert_array_equal(c.beta01, 500.0)
    np.testing.assert_array_equal(c.beta02, 5000.0)
    np.testing.assert_array_equal(c.beta03, 5000.0)
    np.testing.assert_array_equal(c.beta04, [50000, 50000, 45000, 40000, 40000, 40000])
    np.testing.assert_array_equal(c.beta1, [400, 400, 350, 250, 200, 200])
    np.testing.assert_array_equal(c.zeta, [0.95, 0.95, 0.98, 0.98, 0.98, 0.99])
    assert c.beta1.flags.writeable is False
    p = load_controller_config(None, "pi")
    assert isinstance(p, PIConfig)
    np.testing.assert_array_equal(p.beta0, 0.0)
    np.testing.assert_array_equal(p.beta2, 0.0)
    assert p.feedforward == "off"


def test_override_scalar_and_list(tmp_path):
    f = write(tmp_path, "[adrc]\nbeta1 = 300\nbeta2 = [3000, 3000, 3000, 3000, 3000, 2000]\n")
    c = load_controller_config(f, "adrc")
    np.testing.assert_array_equal(c.beta1, 300.0)
    assert c.beta2[-1] == 2000.0
    assert c.source == str(f)


@pytest.mark.parametrize("text,key,words", [
    ("[adrc]\nbeta5 = 3\n", "adrc.beta5", "known key"),
    ("[adrc]\nbeta1 = [1, 2, 3]\n", "adrc.beta1", "exactly 6"),
    ("[adrc]\nbeta03 = -5000\n", "adrc.beta03", "> 0"),
    ("[pi]\nbeta0 = -1\n", "pi.beta0", ">= 0"),
    ("[adrc]\nh1 = 0.0021\n", "adrc.h1", "multiple of the 0.0002 s tick"),
    ("[adrc]\nh0 = 0.0004\n", "adrc.h0", "equal to h2"),
    ("[adrc]\nfeedforward = \"some\"\n", "adrc.feedforward", "one of"),
    ("[adrc]\nvelocity_feedforward = 1\n", "adrc.velocity_feedforward", "one of"),
    ("[adrc]\nvelocity_limit_scale = true\n", "adrc.velocity_limit_scale", "a number"),
    ("[adrc]\ntd_reference = \"yes\"\n", "adrc.td_reference", "true or false"),
    ("[adrcc]\nbeta1 = 1\n", "adrcc", "table named"),
    ("[adrc]\nbeta01 = 2000\n", "adrc.beta02", "stable Euler ESO"),
    ("[adrc]\nbeta1 = 1100\n", "adrc.beta1", "h1 * slope < 2"),
    # Table 2's velocity gain 5000 on joints 1-2: pole 1 - h2 (beta03 + beta2) = -1
    ("[adrc]\nbeta2 = [5000, 5000, 4000, 4000, 4000, 4000]\n", "adrc.beta2", "h2 (beta03 + slope) < 2"),
    # Table 2's PI gains read in motor units: h2 beta3 = 2, h1 beta1 = 2
    ("[pi]\nbeta3 = [10000, 10000, 8000, 8000, 5000, 5000]\n", "pi.beta3", "h2 * slope < 2"),
    ("[pi]\nbeta1 = [1000, 1000, 800, 500, 500, 500]\n", "pi.beta1", "h1 * slope < 2"),
    ("[adrc2]\nkp = 1e9\n", "adrc2.kp", "spectral radius"),
    # b0 = zeta b: zeta = 0.45 makes the Table 2 loops oscillate on an exact motor
    ("[adrc]\nzeta = 0.45\n", "adrc.zeta", ">= 0.6"),
    ("[pi]\nzeta = 1e-320\n", "pi.zeta", ">= 0.6"),
    # PI integral gains: the sampled PI loop has the first-order ESO's rule (h^2 beta_i < h beta_p)
    ("[pi]\nbeta0 = 1e7\n", "pi.beta0", "stable sampled PI"),
    ("[pi]\nbeta2 = 1e9\n", "pi.beta2", "stable sampled PI"),
    # a misspelt key in another table of the same file is not ignored
    ("[adrc]\nbeta01 = 500.0\n[pi]\nbta1 = 400.0\n", "pi.bta1", "known key"),
])
def test_bad_values_refused_with_clear_message(tmp_path, text, key, words):
    f = write(tmp_path, text)
    kind = "pi" if text.startswith("[pi]") else "adrc2" if text.startswith("[adrc2]") else "adrc"
    with pytest.raises(ConfigError) as ei:
        load_controller_config(f, kind)
    msg = str(ei.value)
    assert str(f) in msg and key in msg and words in msg, msg
    assert ei.value.key == key


def test_fair_pi_integral_gains_of_the_docs_are_accepted(tmp_path):
    # docs/controllers.md's recommended integral gains (zero a decade below each bandwidth)
    cfg = load_controller_config(write(tmp_path, "[pi]\nbeta0 = 16000\nbeta2 = 1.6e6\n"), "pi")
    assert cfg.beta0[0] == 16000 and cfg.beta2[0] == 1.6e6


def test_tick_must_be_positive():
    for tick in (0.0, -2e-4, float("nan")):
        with pytest.raises(ConfigError, match="tick"):
            load_controller_config(None, "adrc", tick=tick)


def test_tick_is_an_argument(tmp_path):
    f = write(tmp_path, "[adrc]\nh1 = 0.0025\n")
    with pytest.raises(ConfigError):
        load_controller_config(f, "adrc", tick=2e-4)
    c = load_controller_config(None, "adrc", tick=1e-4)
    assert c.tick == 1e-4


def test_unknown_kind_and_missing_file(tmp_path):
    with pytest.raises(ConfigError):
        load_controller_config(None, "pid")
    with pytest.raises(ConfigError):
        load_controller_config(tmp_path / "nope.toml", "adrc")
    with pytest.raises(ConfigError) as ei:
        load_controller_config(write(tmp_path, "[adrc\n"), "adrc")
    assert "TOML" in str(ei.value)
