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

from .._infra.jit import njit
from .primitives import fal, linear_zone_gain

__all__ = [
    "eso_error",
    "euler_eso_predict",
    "discrete_eso_correct",
    "discrete_eso_predict",
    "discrete_eso_gains",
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
    ks = np.broadcast_arrays(*[np.atleast_1d(linear_zone_gain(b, a, d))
                              for b, a, d in zip(betas, alphas, deltas)])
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


# ---------------------------------------------------------------------------- compiled updates
# z is (order + 1, n): z[0] estimates y, z[-1] the extended state; e is (n,).

@njit(refcount=False)
def eso_error(z, y, e):
    """Observer error ``e = z1 - y_k`` of tick ``k`` (every ESO form)."""
    for j in range(e.size):
        e[j] = z[0, j] - y[j]


@njit(refcount=False)
def euler_eso_predict(z, e, u, h, beta, alpha, delta, live, use_live):
    """Euler step of the nonlinear ESO, Eq. 19/20 (order 1) and Eq. 30/32 (order 2), in place.

    With the error ``e = z1 - y_k`` of :func:`eso_error` and gains ``g_i(e) = beta_0i fal(e,
    alpha_i, delta_i)`` (Eq. 32; ``alpha_i = 1`` is the linear ESO with bandwidth gains)::

        order 1:  z1 += h (z2 + u - g1);  z2 += -h g2
        order 2:  z1 += h (z2 - g1);  z2 += h (z3 + u - g2);  z3 += -h g3

    (old states on the right). ``u`` acts over ``[t_k, t_k + h]``; afterwards ``z`` is the estimate
    for ``t_{k+1}``. With ``use_live``, a joint whose ``live`` is 0 keeps its extended state.
    """
    s = z.shape[0]
    for j in range(e.size):
        ej = e[j]
        g0 = -h * beta[0, j] * fal(ej, alpha[0, j], delta[0, j])
        g1 = -h * beta[1, j] * fal(ej, alpha[1, j], delta[1, j])
        if s == 2:
            if use_live:
                g1 = g1 * live[j]
            z[0, j] = z[0, j] + (g0 + (z[1, j] + u[j]) * h)
            z[1, j] = z[1, j] + g1
        else:
            g2 = -h * beta[2, j] * fal(ej, alpha[2, j], delta[2, j])
            if use_live:
                g2 = g2 * live[j]
            z1, z2, z3 = z[0, j], z[1, j], z[2, j]
            z[0, j] = z1 + (g0 + z2 * h)
            z[1, j] = z2 + (g1 + (z3 + u[j]) * h)
            z[2, j] = z3 + g2


@njit(refcount=False)
def discrete_eso_correct(z, y, L, e, live, use_live):
    """Current-estimator correction of the exactly discretised linear ESO: ``z <- z + L (y_k - z1)``
    (``e = z1 - y_k``); afterwards ``z`` is the estimate at ``t_k``. ``live`` as in
    :func:`euler_eso_predict`, on the extended state's correction."""
    s = z.shape[0]
    for j in range(e.size):
        ej = z[0, j] - y[j]
        e[j] = ej
        for i in range(s):
            le = L[i, j] * ej
            if use_live and i == s - 1:
                le = le * live[j]
            z[i, j] = z[i, j] - le


@njit(refcount=False)
def discrete_eso_predict(z, u, h):
    """Exact ZOH prediction of the linear ESO, ``z <- Phi z + Gamma u_k``, in place::

        order 1:  z1 += h (z2 + u)
        order 2:  z1 += h^2/2 (z3 + u) + h z2;  z2 += h (z3 + u)
    """
    s = z.shape[0]
    for j in range(z.shape[1]):
        if s == 2:
            z[0, j] = z[0, j] + (z[1, j] + u[j]) * h
        else:
            t = z[2, j] + u[j]
            z[0, j] = z[0, j] + t * (h * h / 2)
            z[0, j] = z[0, j] + z[1, j] * h
            z[1, j] = z[1, j] + t * h


def discrete_eso_gains(h: float, omega_o, order: int) -> np.ndarray:
    """Gains ``L`` ``(order+1, n)`` of the current-estimator ESO placing every eigenvalue of
    ``(I - L C) Phi`` at ``exp(-omega_o h)`` (Ackermann); construction only, not per tick."""
    Phi, _ = _phi_gamma(h, order)
    s = order + 1
    w = np.atleast_1d(np.asarray(omega_o, dtype=float))
    p = np.exp(-w * h)
    C = np.zeros(s)
    C[0] = 1.0
    O = np.array([C @ np.linalg.matrix_power(Phi, i + 1) for i in range(s)])
    es = np.zeros(s)
    es[-1] = 1.0
    Oinv_es = np.linalg.solve(O, es)
    L = np.zeros((s, w.size))
    for j in range(w.size):
        poly = np.poly(np.full(s, p[j]))
        phi = sum(c * np.linalg.matrix_power(Phi, s - i) for i, c in enumerate(poly))
        L[:, j] = phi @ Oinv_es
    return L


def _phi_gamma(h, order):
    if order == 1:
        return np.array([[1.0, h], [0.0, 1.0]]), np.array([h, 0.0])
    if order == 2:
        return (np.array([[1.0, h, h * h / 2], [0.0, 1.0, h], [0.0, 0.0, 1.0]]),
                np.array([h * h / 2, h, 0.0]))
    raise ValueError("order must be 1 or 2")


# ---------------------------------------------------------------------------- Python holders
class _ObserverState:
    """The state ``z`` (one row per observer state) and error ``e`` shared by both ESO forms."""

    z: np.ndarray
    e: np.ndarray

    def _init_state(self, s):
        self.z = np.zeros((s, self.n))
        self.e = np.zeros(self.n)
        self.live = np.ones(self.n)     # 0 freezes the extended state of a joint (anti-windup)
        self.use_live = False

    def reset(self, y0, *rest) -> None:
        """Start at ``z1 = y0``, other states ``rest`` (default 0)."""
        self.z[:] = 0.0
        self.z[0] = y0
        for i, v in enumerate(rest):
            self.z[i + 1] = v
        self.e[:] = 0.0

    def _v(self, x):
        return np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float), (self.n,)))

    def update(self, y, u) -> None:
        """``correct(y); predict(u)`` (the paper's one-line form)."""
        self.correct(y)
        self.predict(u)


class EulerESO(_ObserverState):
    """Nonlinear (or linear) ESO of order 1 or 2 in the paper's Euler form, Eq. 19/20/30/32.

    Holds the state for Python callers; the update is :func:`eso_error` +
    :func:`euler_eso_predict`, the functions the controllers' compiled tasks call.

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
        After ``correct(y_k)`` it is the estimate of t_k (the prior made at the previous step);
        after ``predict(u_k)`` the estimate for t_{k+1}.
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
        self._init_state(s)

    def correct(self, y) -> None:
        """Observer error ``e = z1 - y_k`` (z unchanged: it already is the estimate of t_k)."""
        eso_error(self.z, self._v(y), self.e)

    def predict(self, u) -> None:
        """Euler step with the input ``u_k`` over ``[t_k, t_k + h]``; z becomes the t_{k+1} estimate."""
        euler_eso_predict(self.z, self.e, self._v(u), self.h, self.betas, self.alphas, self.deltas,
                          self.live, self.use_live)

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

    Holds the state for Python callers; the update is :func:`discrete_eso_correct` +
    :func:`discrete_eso_predict`.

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
        Observer gains (:func:`discrete_eso_gains`).
    """

    def __init__(self, h: float, omega_o, order: int = 1, n: int = 1):
        self.h = float(h)
        self.n = int(n)
        self.order = int(order)
        w = _vec(omega_o, self.n)
        if np.any(w <= 0):
            raise ValueError("DiscreteESO needs omega_o > 0")
        self.omega_o = w
        self.Phi, self.Gamma = _phi_gamma(self.h, self.order)
        self.p = np.exp(-w * self.h)
        self.L = discrete_eso_gains(self.h, w, self.order)
        self._init_state(self.order + 1)

    def correct(self, y) -> None:
        """``z <- z + L (y_k - z1)``: z becomes the estimate at t_k."""
        discrete_eso_correct(self.z, self._v(y), self.L, self.e, self.live, self.use_live)

    def predict(self, u) -> None:
        """``z <- Phi z + Gamma u_k``: z becomes the prediction for t_{k+1}."""
        discrete_eso_predict(self.z, self._v(u), self.h)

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
