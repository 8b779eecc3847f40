"""The study figures draw what they are given: the ECDF's steps, its top at the finished share."""

import numpy as np

from adrcarm import plots


def test_ecdf_steps_and_tops_out_at_the_share_that_finished():
    fig = plots.study_distribution_figure({"ADRC": [0.03, 0.01, 0.02], "PI": [0.2, 0.3]}, 0.05, "error [mm]",
                                          "t", diverged={"PI": 2})
    ax = fig.axes[0]
    lines = {ln.get_label().split(" (")[0]: ln for ln in ax.get_lines()}
    x, y = lines["ADRC"].get_data()
    np.testing.assert_allclose(x, [0.01, 0.01, 0.02, 0.03])
    np.testing.assert_allclose(y, [0, 1 / 3, 2 / 3, 1])
    _, y = lines["PI"].get_data()
    assert y[-1] == 0.5                               # 2 of 4 runs finished
    assert "2 diverged" in lines["PI"].get_label()


def test_sensitivity_bars_carry_the_indices_and_their_intervals():
    ind = [plots.SensitivityIndices("ADRC", ["a", "b"], S1=[0.6, 0.1], S1_conf=[0.05, 0.02], ST=[0.7, 0.2],
                                    ST_conf=[0.06, 0.03])]
    fig = plots.study_sensitivity_figure(ind, "sobol", "t")
    widths = [p.get_width() for p in fig.axes[0].patches]
    np.testing.assert_allclose(widths, [0.6, 0.1])
    np.testing.assert_allclose([p.get_width() for p in fig.axes[1].patches], [0.7, 0.2])
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["a", "b"]
