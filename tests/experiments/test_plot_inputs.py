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
