"""Extended state observers (Eq. 19, 20, 29-35), vectorised over ``n`` joints.

Every observer splits one sampling step in two calls so that the caller can compare like with like:

``correct(y_k)``
    takes the measurement of tick ``k``; afterwards ``z`` is the estimate **at t_k**.
``predict(u_k)``
    takes the input that acts over ``[t_k, t_k + h]``; afterwards ``z`` is the estimate for
    **t_{k+1}** (the prior of the next ``correct``).

``update(y, u) = correct(y); predict(u)`` is the one-line form of the paper.

Anti-windup hook: with ``use_live = True``, joints whose ``live`` entry is 0 keep their extended
state (the disturbance estimate) frozen in that step; the cascade ADRC uses it to stop ESO1's
``z12`` from integrating the speed the saturated current cannot deliver.

Observer model (order ``m`` = 1 or 2, ``m + 1`` states)::

    m = 1 :  y' = x2 + u                 (x2 = the extended state, the "disturbance")
    m = 2 :  y' = x2,  x2' = x3 + u       (x3 = the extended state)

``u`` enters the last non-extended derivative directly, i.e. it is already in the units of that
derivative (``b0`` times a current, or a velocity command): the observers know nothing of ``b0``.

Two discretisations:

* :class:`EulerESO` -- the paper's forward-Euler form (Eq. 19, 20, 30 with Eq. 32 gains
  ``g_i(e) = beta_0i fal(e, alpha_i, delta_i)``; ``alpha_i = 1`` is linear). ``correct`` only
  computes the error ``e = z1 - y_k`` (the prior ``z`` made at the previous step with the input
  of that step is the estimate of t_k from samples up to t_{k-1}); ``predict`` does the Euler step.
* :class:`DiscreteESO` -- linear, exact ZOH discretisation in the *current estimator* form,
  ``z <- z + L (y_k - z1)`` (estimate at t_k including y_k) then ``z <- Phi z + Gamma u_k``,
  with ``L`` placing all eigenvalues of the error matrix ``(I - L C) Phi`` at ``exp(-omega_o h)``.

:func:`bandwidth_gains` gives the bandwidth parameterisation (all continuous poles at
``-omega_o``): ``(2 w, w^2)`` for m = 1, ``(3 w, 3 w^2, w^3)`` for m = 2.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "EulerESO",
    "DiscreteESO",
    "FirstOrderESO",
    "SecondOrderESO",
    "LinearESO",
    "bandwidth_gains",
    "euler_error_matrix",
    "euler_stable",
]


def _vec(x, n):
    return np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy()


def bandwidth_gains(omega_o: ArrayLike, order: int) -> list[np.ndarray]:
    """Gains of a linear ESO with every continuous pole at ``-omega_o`` (``omega_o`` in rad/s).

    ``order = 1``: ``beta = (2 w, w^2)``; ``order = 2``: ``beta = (3 w, 3 w^2, w^3)``.
    """
    w = np.asarray(omega_o, dtype=float)
    if order == 1:
        return [2.0 * w, w**2]
    if order == 2:
        return [3.0 * w, 3.0 * w**2, w**3]
    raise ValueError("order must be 1 or 2")


def _linear_slopes(betas, alphas, deltas):
    """Largest slope of each ``beta fal(e, alpha, delta)``: ``beta delta^(alpha-1)`` (linear zone)."""
    out = []
    for b, a, d in zip(betas, alphas, deltas):
        b, a, d = (np.asarray(v, dtype=float) for v in (b, a, d))
        out.append(np.where(a >= 1.0, b, b * np.power(np.maximum(d, 1e-300), a - 1.0)))
    return out


def euler_error_matrix(h: float, betas, alphas=None, deltas=None) -> np.ndarray:
    """Error matrices ``I + h A`` of the Euler ESO linearised in the fal linear zone, ``(n, s, s)``.

    ``A`` is the companion matrix of ``e' = A e``: first column ``-k_i`` (``k_i`` = the largest
    slope of ``g_i``), ones on the superdiagonal.
    """
    s = len(betas)
    if alphas is None:
        alphas = [1.0] * s
    if deltas is None:
        deltas = [1.0] * s
    ks = np.broadcast_arrays(*[np.atleast_1d(k) for k in _linear_slopes(betas, alphas, deltas)])
    n = ks[0].shape[0]
    M = np.zeros((n, s, s))
    for i in range(s):
        M[:, i, 0] = -h * ks[i]
        M[:, i, i] += 1.0
        if i + 1 < s:
            M[:, i, i + 1] = h
    return M


def euler_stable(h: float, betas, alphas=None, deltas=None, margin: float = 1.0) -> np.ndarray:
    """Per-joint test: spectral radius of :func:`euler_error_matrix` ``< margin``.

    For the first-order ESO this is the Jury test of ``z^2 + (k1 - 2) z + (1 - k1 + k2)``
    with ``k1 = h beta_01``, ``k2 = h^2 beta_02 delta^(alpha-1)``:
    ``0 < k2 < k1``, ``k1 - k2 < 2``, ``4 - 2 k1 + k2 > 0`` (for Table 2: ESO1 ``k1 = 1``,
    ``k2 = 0.45``; ESO2 ``k1 = 1``, ``k2 = 0.14``).
    """
    M = euler_error_matrix(h, betas, alphas, deltas)
    rho = np.max(np.abs(np.linalg.eigvals(M)), axis=-1)
    return rho < margin


class _ObserverState:
    """The state ``z`` (one row per observer state) and error ``e`` shared by both ESO forms."""

    z: np.ndarray
    e: np.ndarray

    def reset(self, y0, *rest) -> None:
        """Start at ``z1 = y0``, other states ``rest`` (default 0)."""
        self.z[:] = 0.0
        self.z[0] = y0
        for i, v in enumerate(rest):
            self.z[i + 1] = v
        self.e[:] = 0.0


class EulerESO(_ObserverState):
    """Nonlinear (or linear) ESO of order 1 or 2 in the paper's Euler form, Eq. 19/20/30/32.

    Parameters
    ----------
    h : float
        Observer step [s] (h1 for ESO1, h2 for ESO2).
    betas : sequence of float or (n,) arrays
        ``beta_01, beta_02[, beta_03]``: 2 gains (order 1) or 3 gains (order 2).
    alphas, deltas : sequences, optional
        fal exponents and linear-zone widths of each channel, ``g_i(e) = beta_0i fal(e, alpha_i,
        delta_i)`` (Eq. 32). Defaults: Eq. 19 for order 1 -- channel 1 linear (alpha = 1),
        channel 2 ``fal(e, 0.5, h)``; order 2: ``(1, 0.5, 0.25)`` with ``delta = h``.
    n : int
        Number of joints.

    Attributes
    ----------
    z : (order+1, n) ndarray
        The state; ``z[0]`` estimates y, ``z[-1]`` the extended state (lumped disturbance).
        See the module docstring for the instant it refers to after ``correct``/``predict``.
    e : (n,) ndarray
        Last observer error ``z1 - y``.
    """

    def __init__(self, h: float, betas, alphas=None, deltas=None, n: int = 1):
        s = len(betas)
        if s not in (2, 3):
            raise ValueError("EulerESO needs 2 (order 1) or 3 (order 2) gains")
        self.order = s - 1
        self.n = int(n)
        self.h = float(h)
        if alphas is None:
            alphas = [1.0, 0.5] if s == 2 else [1.0, 0.5, 0.25]
        if deltas is None:
            deltas = [self.h] * s
        self.betas = np.array([_vec(b, self.n) for b in betas])
        self.alphas = np.array([_vec(a, self.n) for a in alphas])
        self.deltas = np.array([_vec(d, self.n) for d in deltas])
        if np.any(self.betas <= 0) or np.any(self.alphas <= 0) or np.any(self.alphas > 1):
            raise ValueError("EulerESO needs beta > 0 and 0 < alpha <= 1")
        if np.any(self.deltas <= 0):
            raise ValueError("EulerESO needs delta > 0")
        self._linear = [bool(np.all(self.alphas[i] == 1.0)) for i in range(s)]
        self._am1 = self.alphas - 1.0
        self._nhb = -self.h * self.betas        # -h beta_0i, (s, n)
        self._hvec = np.full(self.n, self.h)
        self.z = np.zeros((s, self.n))
        self.e = np.zeros(self.n)
        self._g = np.zeros((s, self.n))         # -h g_i(e): the correction part of the step
        self._t = np.zeros(self.n)
        self.live = np.ones(self.n)     # 0 freezes the extended state of a joint (anti-windup)
        self.use_live = False
        # row views and per-channel constants, built once (no indexing per tick)
        self._zr = [self.z[i] for i in range(s)]
        self._gr = [self._g[i] for i in range(s)]
        self._chan = [
            (self._g[i], self._nhb[i], self._linear[i], self.deltas[i], self._am1[i]) for i in range(s)
        ]

    def correct(self, y) -> None:
        """Observer error ``e = z1 - y_k`` (z unchanged: it already is the estimate of t_k)."""
        e, t = self.e, self._t
        np.subtract(self._zr[0], y, e)
        for g, nhb, lin, dl, am1 in self._chan:    # 2 or 3 channels, vectorised over joints
            if lin:
                np.multiply(nhb, e, g)
            else:                                  # -h beta fal(e) = -h beta e max(|e|, delta)^(a-1)
                np.absolute(e, t)
                np.maximum(t, dl, out=t)
                np.power(t, am1, t)
                np.multiply(t, e, t)
                np.multiply(nhb, t, g)

    def predict(self, u) -> None:
        """Euler step with the input ``u_k`` over ``[t_k, t_k + h]``; z becomes the t_{k+1} estimate."""
        t, hv = self._t, self._hvec
        g = self._gr
        z = self._zr
        if self.use_live:
            np.multiply(g[-1], self.live, g[-1])
        if self.order == 1:
            # z1 += h (z2 + u) - h b1 fal1(e);  z2 += -h b2 fal2(e)   (one add on the stacked state)
            np.add(z[1], u, t)
            np.multiply(t, hv, t)
            np.add(g[0], t, g[0])
            np.add(self.z, self._g, self.z)
        else:
            # z1 += h z2 - h g1;  z2 += h (z3 + u) - h g2;  z3 += -h g3  (old z2, z3 on the right)
            np.multiply(z[1], hv, t)
            np.add(g[0], t, g[0])
            np.add(z[2], u, t)
            np.multiply(t, hv, t)
            np.add(g[1], t, g[1])
            np.add(self.z, self._g, self.z)

    def update(self, y, u) -> None:
        """``correct(y); predict(u)`` (Eq. 19/20 written in one step)."""
        self.correct(y)
        self.predict(u)

    def error_matrix(self) -> np.ndarray:
        """``(n, s, s)`` Euler error matrices in the fal linear zone (see :func:`euler_error_matrix`)."""
        return euler_error_matrix(self.h, list(self.betas), list(self.alphas), list(self.deltas))


def FirstOrderESO(h, beta01, beta02, n, alpha=(1.0, 0.5), delta=None) -> EulerESO:
    """First-order nonlinear ESO of Eq. 19/20: ``z1 += h (z2 - beta01 e + u)``,
    ``z2 -= h beta02 fal(e, 0.5, h)`` by default (general Eq. 32 fal gains via ``alpha``/``delta``)."""
    delta = (h, h) if delta is None else delta
    return EulerESO(h, [beta01, beta02], list(alpha), list(delta), n)


def SecondOrderESO(h, beta01, beta02, beta03, n, alpha=(1.0, 0.5, 0.25), delta=None) -> EulerESO:
    """Second-order (3-state) nonlinear ESO of Eq. 30/32 for the Fig. 4 structure."""
    delta = (h, h, h) if delta is None else delta
    return EulerESO(h, [beta01, beta02, beta03], list(alpha), list(delta), n)


class DiscreteESO(_ObserverState):
    """Linear ESO, exact ZOH discretisation, current-estimator form (order 1 or 2).

    Parameters
    ----------
    h : float
        Step [s].
    omega_o : float or (n,) array
        Observer bandwidth [rad/s]; all eigenvalues of the error matrix ``(I - L C) Phi`` are
        placed at ``p = exp(-omega_o h)``, the exact image of the continuous poles ``-omega_o``.
    order : int
        1 (states y, d) or 2 (states y, y', d).
    n : int
        Number of joints.

    Attributes
    ----------
    z : (order+1, n)
        After ``correct(y_k)``: the filtered estimate at t_k (uses y_k). After ``predict(u_k)``:
        the prediction for t_{k+1}.
    L : (order+1, n)
        Observer gains.
    """

    def __init__(self, h: float, omega_o, order: int = 1, n: int = 1):
        self.h = float(h)
        self.n = int(n)
        self.order = int(order)
        s = self.order + 1
        w = _vec(omega_o, self.n)
        if np.any(w <= 0):
            raise ValueError("DiscreteESO needs omega_o > 0")
        self.omega_o = w
        h = self.h
        if self.order == 1:
            Phi = np.array([[1.0, h], [0.0, 1.0]])
            Gam = np.array([h, 0.0])
        elif self.order == 2:
            Phi = np.array([[1.0, h, h * h / 2], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
            Gam = np.array([h * h / 2, h, 0.0])
        else:
            raise ValueError("order must be 1 or 2")
        self.Phi, self.Gamma = Phi, Gam
        C = np.zeros(s)
        C[0] = 1.0
        self.p = np.exp(-w * h)
        self.L = np.zeros((s, self.n))
        # Ackermann for the current estimator: L = phi(Phi) [C Phi; C Phi^2; ...]^-1 e_s
        O = np.array([C @ np.linalg.matrix_power(Phi, i + 1) for i in range(s)])
        es = np.zeros(s)
        es[-1] = 1.0
        Oinv_es = np.linalg.solve(O, es)
        for j in range(self.n):            # construction only, not per tick
            poly = np.poly(np.full(s, self.p[j]))
            phi = sum(c * np.linalg.matrix_power(Phi, s - i) for i, c in enumerate(poly))
            self.L[:, j] = phi @ Oinv_es
        self.z = np.zeros((s, self.n))
        self.e = np.zeros(self.n)
        self._t = np.zeros(self.n)
        self._t2 = np.zeros(self.n)
        self._Le = np.zeros((s, self.n))
        self.live = np.ones(self.n)     # 0 freezes the extended state of a joint (anti-windup)
        self.use_live = False
        self._hvec = np.full(self.n, h)
        self._h2 = np.full(self.n, h * h / 2)

    def correct(self, y) -> None:
        """``z <- z + L (y_k - z1)``: z becomes the estimate at t_k."""
        np.subtract(self.z[0], y, out=self.e)
        np.multiply(self.L, self.e, out=self._Le)
        if self.use_live:
            np.multiply(self._Le[-1], self.live, self._Le[-1])
        np.subtract(self.z, self._Le, out=self.z)

    def predict(self, u) -> None:
        """``z <- Phi z + Gamma u_k``: z becomes the prediction for t_{k+1}."""
        z, t = self.z, self._t
        if self.order == 1:
            np.add(z[1], u, out=t)
            np.multiply(t, self._hvec, out=t)
            np.add(z[0], t, out=z[0])
        else:
            t2 = self._t2
            np.add(z[2], u, out=t)                 # x2' = x3 + u, constant over the step
            np.multiply(t, self._h2, out=t2)
            np.add(z[0], t2, out=z[0])             # z1 += h^2/2 (z3 + u)
            np.multiply(z[1], self._hvec, out=t2)
            np.add(z[0], t2, out=z[0])             # z1 += h z2
            np.multiply(t, self._hvec, out=t)
            np.add(z[1], t, out=z[1])              # z2 += h (z3 + u)

    def update(self, y, u) -> None:
        """``correct(y); predict(u)``."""
        self.correct(y)
        self.predict(u)

    def error_matrix(self) -> np.ndarray:
        """``(n, s, s)`` error dynamics matrices ``(I - L C) Phi`` (eigenvalues = ``p``)."""
        s = self.order + 1
        C = np.zeros(s)
        C[0] = 1.0
        return np.array([(np.eye(s) - np.outer(self.L[:, j], C)) @ self.Phi for j in range(self.n)])


def LinearESO(h, omega_o, order: int = 1, n: int = 1, form: str = "exact"):
    """Linear ESO with bandwidth parameterisation.

    ``form="euler"``: :class:`EulerESO` with :func:`bandwidth_gains` (paper's Euler form);
    ``form="exact"``: :class:`DiscreteESO` (poles exactly at ``exp(-omega_o h)``).
    """
    if form == "euler":
        betas = bandwidth_gains(omega_o, order)
        s = order + 1
        return EulerESO(h, betas, [1.0] * s, [1.0] * s, n)
    if form == "exact":
        return DiscreteESO(h, omega_o, order, n)
    raise ValueError("form must be 'euler' or 'exact'")
