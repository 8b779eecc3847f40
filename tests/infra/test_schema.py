"""The schema toolkit: the one did-you-mean rule and the table and number checks."""

from __future__ import annotations

import difflib
import math

import pytest

from adrcarm._infra.schema import CUTOFF, check_table, closest, did_you_mean, number, unknown_key
from adrcarm.errors import ConfigError


@pytest.mark.parametrize("word, known, hint", [
    ("jr650", ["jr605", "ur5", "panda"], "jr605"),      # two letters swapped
    ("ur6", ["jr605", "ur5", "panda"], "ur5"),
    ("paylaod", ["payload", "tool"], "payload"),
    ("ADRC", ["adrc", "pi"], "adrc"),                    # case aside
    ("pi", ["ur5", "jr605"], None),                      # nothing like it
    ("j3", ["j1", "j2x"], None),
])
def test_closest(word, known, hint):
    assert closest(word, known) == hint


def test_the_cutoff_is_difflibs_default():
    assert CUTOFF == 0.6 == difflib.get_close_matches.__defaults__[1]


def test_did_you_mean_text():
    assert did_you_mean("fricton_scale", ["friction_scale"], "plant") == "did you mean 'plant.friction_scale'? "
    assert did_you_mean("zzz", ["friction_scale"]) == ""


def test_unknown_key_and_check_table_name_file_key_value_and_the_keys():
    e = unknown_key("s.toml", "plant", "fricton_scale", 2.0, ["friction_scale", "preset"])
    assert str(e) == ("s.toml: plant.fricton_scale = 2.0: unknown key; did you mean 'plant.friction_scale'? "
                      "known here: friction_scale, preset")
    with pytest.raises(ConfigError, match=r"r.toml: links\[0\].mas = 1: unknown key; did you mean 'mass'\? "
                                          r"valid keys here: com, inertia, mass"):
        check_table("r.toml", {"mas": 1}, "links[0]", {"mass", "com", "inertia"})
    with pytest.raises(ConfigError, match=r"r.toml: links\[0\].mass = None: missing required key"):
        check_table("r.toml", {}, "links[0]", {"mass"}, {"mass"})


def test_number():
    assert number("f", "k", 3) == 3.0
    assert number("f", "k", "inf", allow_inf=True) == math.inf
    for bad, msg in ((True, "a number"), ("3", "a number"), (math.nan, r"a number \(finite\)")):
        with pytest.raises(ConfigError, match=f"f: k = .*: {msg}"):
            number("f", "k", bad)
