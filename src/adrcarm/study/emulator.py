"""Gaussian-process emulators of a history match's outputs (scikit-learn).

An emulator stands in for the simulator between waves: fitted on the plants of one wave (their
unit-cube coordinates and one simulated output each), it predicts the output and its own
standard deviation anywhere in the ranges, so the next wave can be drawn where the emulator's
implausibility (Craig, Goldstein, Seheult and Smith 1997; Vernon, Goldstein and Bower 2010, Eq. 2)

    I(x) = |z - E[f(x)]| / sqrt(V_obs + V_seed + V_disc + Var[f(x)])

is at most the cutoff, without simulating the candidates that are ruled out.

The kernel is a constant times an anisotropic Matern 5/2 (one length scale per unknown: some
unknowns matter far more than others) plus a white-noise term, which takes up the noise seeds'
spread of the fitted medians instead of forcing the emulator through them.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np


@dataclass
class Emulator:
    """One output's Gaussian process over the unit cube of the sampled unknowns."""

    output: str
    gp: object
    n_train: int

    def predict(self, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean and standard deviation of the output at unit-cube points ``U`` (n, d); the
        fitted white noise is left out of the standard deviation (it is the seeds' spread, which
        the implausibility counts on its own)."""
        mu, sd = self.gp.predict(np.atleast_2d(U), return_std=True)
        noise = float(self.gp.kernel_.k2.noise_level) * float(getattr(self.gp, "_y_train_std", 1.0)) ** 2
        return mu, np.sqrt(np.maximum(sd ** 2 - noise, 0.0))


def fit_emulator(output: str, U: np.ndarray, y: np.ndarray, seed: int = 0) -> Emulator:
    """A Gaussian process of ``y`` at unit-cube points ``U`` (finite values only), hyperparameters
    by maximum likelihood with a few restarts."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    U = np.atleast_2d(np.asarray(U, float))
    y = np.asarray(y, float)
    ok = np.isfinite(y)
    U, y = U[ok], y[ok]
    d = U.shape[1]
    kernel = (ConstantKernel(1.0, (1e-3, 1e3)) * Matern(length_scale=np.full(d, 0.3), length_scale_bounds=(1e-2, 1e2), nu=2.5)
              + WhiteKernel(1e-2, (1e-8, 1.0)))
    gp = GaussianProcessRegressor(kernel, normalize_y=True, n_restarts_optimizer=2, random_state=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gp.fit(U, y)
    return Emulator(output, gp, int(len(y)))
