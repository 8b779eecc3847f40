"""The figures take typed plot inputs; a dict of the same fields still works, a wrong key does not."""

import numpy as np
import pytest

from adrcarm import plots

T = np.linspace(0.0, 1.0, 201)
REF = np.c_[20 * np.cos(2 * np.pi * T), 20 * np.sin(2 * np.pi * T), np.zeros_like(T)]


def test_dataclass_and_dict_inputs_draw_the_same_figure():
    e = 0.01 * (1 + np.sin(7 * T))
    typed = plots.cartesian_error_figure(T, [plots.ErrorTrace("ADRC", e, joint_max_error_rad=np.full(6, 1e-5))], "t")
    plain = plots.cartesian_error_figure(T, [{"label": "ADRC", "error_mm": e,
                                              "joint_max_error_rad": np.full(6, 1e-5)}], "t")
    a, b = typed.axes[0].lines[0], plain.axes[0].lines[0]
    np.testing.assert_array_equal(a.get_ydata(), b.get_ydata())
    assert a.get_label() == b.get_label() == "ADRC: max 20 µm"        # max of e: 0.02 mm
    path = plots.cartesian_path_figure(REF, [plots.PathTrace("PI", REF + 0.1)], "p")
    assert path.adrcarm_magnification >= 1
    joint = plots.joint_tracking_figure(T, [plots.JointTrace("PI", np.sin(T), np.sin(T) - 1e-4)], 2, "j")
    np.testing.assert_allclose(joint.axes[1].lines[-1].get_ydata(), 1e-4 * 1e6)   # the error in urad


def test_a_misspelt_field_is_refused():
    with pytest.raises(ValueError, match="ErrorTrace"):
        plots.cartesian_error_figure(T, [{"label": "x", "error": T}], "t")


def test_study_figures_take_typed_inputs_and_refuse_a_misspelt_field():
    y = {"ADRC": [0.01, 0.02, 0.04]}
    typed = plots.study_factors_figure([plots.FactorValues("plant.payload.mass", {"ADRC": [0.0, 3.0, 6.0]})], y,
                                       "error [mm]", "f")
    plain = plots.study_factors_figure([{"label": "plant.payload.mass", "x": {"ADRC": [0.0, 3.0, 6.0]}}], y,
                                       "error [mm]", "f")
    for fig in (typed, plain):
        np.testing.assert_array_equal(fig.axes[0].lines[0].get_xdata(), [0.0, 3.0, 6.0])
        assert fig.axes[0].get_xlabel() == "plant.payload.mass"
    cat = plots.study_factors_figure([plots.FactorValues("plant.encoder_bits", {"ADRC": [15, 17, 17]},
                                                         categories=("15", "17"))], y, "error [mm]", "c")
    assert [t.get_text() for t in cat.axes[0].get_xticklabels()] == ["15", "17"]
    with pytest.raises(ValueError, match="FactorValues"):
        plots.study_factors_figure([{"label": "a", "values": {"ADRC": [1.0, 2.0, 3.0]}}], y, "e", "t")
    with pytest.raises(ValueError, match="SensitivityIndices"):
        plots.study_sensitivity_figure([{"label": "ADRC", "names": ["a"], "S1": [0.5], "S1_conf": [0.1],
                                         "total": [0.6]}], "sobol", "t")
