"""The sampled-loop stability rules (adrcarm.control.rules): their matrices against scipy."""

import dataclasses

import numpy as np
import pytest
from scipy.signal import cont2discrete

from adrcarm.control import load_controller_config
from adrcarm.control.rules import check_rules, pd_gains, sampled_pd_matrix
from adrcarm.errors import ConfigError


@pytest.mark.parametrize("h", [2e-4, 1e-3, 0.05])
def test_sampled_pd_matrix_is_the_zoh_double_integrator_closed_by_the_pd_law(h):
    """Phi - Gamma [kp kd] with (Phi, Gamma) the ZOH double integrator of scipy's cont2discrete."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    Phi, Gam, *_ = cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), h, method="zoh")
    kp = np.array([1.0, 4e4, 2.5e6])
    kd = np.array([0.5, 300.0, 3e3])
    M = sampled_pd_matrix(h, kp, kd)
    assert M.shape == (3, 2, 2)
    for j in range(3):
        expected = Phi - Gam @ np.array([[kp[j], kd[j]]])
        np.testing.assert_allclose(M[j], expected, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(sampled_pd_matrix(h, kp[j], kd[j]), M[j])


def test_check_rules_refuses_an_exact_observer_beyond_nyquist():
    """omega_o h >= pi is refused, by the one run of the check, before the Euler matrices."""
    cfg = load_controller_config(None, "adrc")
    bad = dataclasses.replace(cfg, omega_o2=np.full(6, 1.01 * np.pi / cfg.h2))
    with pytest.raises(ConfigError, match="Nyquist"):
        check_rules(bad, "<test>", "adrc")
    check_rules(cfg, "<test>", "adrc")


def test_pd_gains_are_the_linear_zone_gains_of_the_nonlinear_law():
    """Eq. 16: fal(e, alpha, delta) = e delta^(alpha - 1) for |e| <= delta, so the nonlinear PD law
    acts on small errors with k delta^(alpha - 1); the linear law keeps its gains."""
    cfg = load_controller_config(None, "adrc2")
    lin = dataclasses.replace(cfg, law="linear")
    kp, kd = pd_gains(lin)
    np.testing.assert_array_equal(kp, np.asarray(cfg.kp, float))
    np.testing.assert_array_equal(kd, np.asarray(cfg.kd, float))
    nl = dataclasses.replace(cfg, law="nonlinear", law_alpha1=0.5, law_alpha2=0.25, law_delta=0.01)
    kp, kd = pd_gains(nl)
    np.testing.assert_allclose(kp, np.asarray(cfg.kp, float) * 0.01 ** -0.5, rtol=1e-13)
    np.testing.assert_allclose(kd, np.asarray(cfg.kd, float) * 0.01 ** -0.75, rtol=1e-13)
