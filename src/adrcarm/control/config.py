"""Controller configuration: frozen dataclasses, TOML loading, validation at the edge.

``load_controller_config(path_or_None, kind, tick=TICK, n=6)`` reads the defaults (Table 2 in
motor units, with the documented interpretations) from ``adrcarm/data/controllers.toml`` and
overlays the ``[kind]`` table of ``path`` if given. ``kind`` is ``"adrc"`` (cascade ADRC, Eq.
19-20), ``"adrc2"`` (second-order ADRC, Fig. 4) or ``"pi"`` (Fig. 8, Eq. 36-38).

Every per-joint value may be written as a scalar (all joints) or a list of ``n`` numbers. All are
validated once here and raise :class:`~adrcarm.errors.ConfigError` naming the file, the key, the
value and what would be right. Stability rules checked (all in the linear zone of fal, where the
slope ``beta delta^(alpha-1)`` is largest):

* every period is a whole multiple of the tick; ``h0 = h2`` (the TD runs in the velocity loop);
  ``h1`` a multiple of ``h2``;
* Euler ESO: spectral radius of ``I + h A`` below 1 (first order: with ``k1 = h beta_01``,
  ``k2 = h^2 beta_02 delta^(alpha-1)``: ``0 < k2 < k1``, ``k1 - k2 < 2``, ``4 - 2k1 + k2 > 0``);
* cascade with an Euler ESO: the law feeds the estimate back into the observer, which gives the
  pole ``1 - h (beta_obs + k)``: ``h1 (beta01 + beta1) < 2``, ``h2 (beta03 + beta2) < 2``
  (Table 2's joints 1-2 sit exactly at 2, hence the default beta2 = 4000);
* a P law on an integrator sampled at ``h`` with slope ``k``: ``0 < h k < 2`` (the error
  multiplier ``1 - h k`` inside the unit circle), i.e. ``h1 beta1 < 2``, ``h2 beta2 < 2``;
  PI: ``h1 beta1 < 2``, ``h2 beta3 < 2``;
* second-order ADRC: the sampled double integrator under the PD law has spectral radius < 1;
* linear Euler ESO with bandwidth ``omega_o``: the same spectral-radius rule.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from .._infra.schema import did_you_mean
from ..errors import ConfigError
from ..tick import TICK
from .._infra.toml import read_toml
from .eso import bandwidth_gains, euler_error_matrix
from .primitives import fal_slope

__all__ = ["ADRCConfig", "ADRC2Config", "PIConfig", "load_controller_config", "DEFAULT_TICK",
           "config_keys", "check_config_kind", "check_config_for_robot", "ZETA_MIN", "ZETA_MAX", "HK_MIN",
           "RHO_MAX"]

#: the simulator tick (:data:`adrcarm.tick.TICK`), every config's default
DEFAULT_TICK = TICK
#: b0 = zeta b: the loops' true gain is beta / zeta, which the h beta rules below do not see. With
#: the Table 2 gains zeta = 0.45 already gives a sustained 4 A oscillation on an exact motor
#: (0.6 decays), so smaller values are refused rather than checked loop by loop.
ZETA_MIN = 0.6
#: Above this the loops' true gain beta / zeta is a decade and more below the tuned one: the
#: controller no longer does what its gains say (zeta = 1e9 switches the feedback off). The
#: cascade rule below (velocity loop at least as fast as the position loop) is usually stricter.
ZETA_MAX = 10.0
#: A loop (or observer) must shrink its error by at least 0.1 % per sample: ``h k >= 1e-3`` for a
#: P law, spectral radius ``<= 1 - 1e-3`` for an observer or the PD loop. Slower, its time
#: constant exceeds 1000 samples (2 s at h1 = 2 ms), longer than the moves it should control:
#: beta1 = 1e-300 is a loop that is not there.
HK_MIN = 1e-3
RHO_MAX = 1.0 - HK_MIN
#: The simulator refuses a joint faster than this many times its speed limit (SimOptions); a
#: velocity limit beyond it could never act.
VELOCITY_LIMIT_SCALE_MAX = 10.0

# kinds of fields: ("joint", lo, lo_inclusive) per-joint arrays; ("period",); ("float", lo, incl);
# ("bool",); ("choice", options)


def _J(lo=0.0, incl=False, hi=None):
    return {"kind": "joint", "lo": lo, "incl": incl, "hi": hi}


def _F(lo=0.0, incl=False):
    return {"kind": "float", "lo": lo, "incl": incl}


_P = {"kind": "period"}
_B = {"kind": "bool"}


def _C(*opts):
    return {"kind": "choice", "options": opts}


def _f(spec, doc=""):
    return field(metadata={"spec": spec, "doc": doc})


_FEEDBACK_POS = ("encoder", "td")
_FEEDBACK_VEL = ("td", "difference")
_ESO = ("nonlinear", "linear_euler", "linear_exact")
_LAW = ("nonlinear", "linear")
_FF = ("full", "gravity", "off")
_B0 = ("rotor", "rotor+link")
_TIMING = ("aligned", "paper")


@dataclass(frozen=True)
class ADRCConfig:
    """Cascade ADRC (Fig. 6, Eq. 19-20). Motor side: rad, rad/s, rad/s^2; currents in A."""

    h0: float = _f(_P, "TD step [s] (= h2)")
    h1: float = _f(_P, "position loop period [s]")
    h2: float = _f(_P, "velocity loop period [s]")
    td_r: np.ndarray = _f(_J(), "feedback TD speed factor r [motor rad/s^2]")
    td_reference: bool = _f(_B, "arrange the transition of the command with a TD")
    td_reference_r: np.ndarray = _f(_J(), "command TD speed factor [motor rad/s^2]")
    feedback_position: str = _f(_C(*_FEEDBACK_POS), "ESO1 input: encoder sample or TD x1")
    feedback_velocity: str = _f(_C(*_FEEDBACK_VEL), "ESO2 input: TD x2 or backward difference")
    eso: str = _f(_C(*_ESO), "observer type")
    beta01: np.ndarray = _f(_J(), "ESO1 gain [1/s]")
    beta02: np.ndarray = _f(_J(), "ESO1 gain [1/s^2 rad^(1-alpha)]")
    beta03: np.ndarray = _f(_J(), "ESO2 gain [1/s]")
    beta04: np.ndarray = _f(_J(), "ESO2 gain")
    eso1_alpha: np.ndarray = _f(_J(0.0, False, 1.0), "fal exponent on the z12 channel")
    eso1_delta: np.ndarray = _f(_J(), "fal delta on the z12 channel [motor rad]")
    eso2_alpha: np.ndarray = _f(_J(0.0, False, 1.0), "fal exponent on the z22 channel")
    eso2_delta: np.ndarray = _f(_J(), "fal delta on the z22 channel [motor rad/s]")
    omega_o1: np.ndarray = _f(_J(), "linear ESO1 bandwidth [rad/s]")
    omega_o2: np.ndarray = _f(_J(), "linear ESO2 bandwidth [rad/s]")
    law: str = _f(_C(*_LAW), "P laws with fal (nonlinear) or linear")
    beta1: np.ndarray = _f(_J(), "position P gain [1/s]")
    beta2: np.ndarray = _f(_J(), "velocity P gain [1/s]")
    law_alpha: np.ndarray = _f(_J(0.0, False, 1.0), "fal exponent of the P laws")
    law_delta: np.ndarray = _f(_J(), "fal delta of the P laws")
    zeta: np.ndarray = _f(_J(ZETA_MIN, True), "b0 = zeta k_m / J (Eq. 13), >= 0.6")
    b0_inertia: str = _f(_C(*_B0), "J in b0: rotor J_m or J_m + M_ii(q_home)/eta^2")
    feedforward: str = _f(_C(*_FF), "current feedforward u_ff")
    velocity_feedforward: str = _f(_C("velocity", "position", "off"),
                                   "eta qd_ref in u1: every h2 (velocity), held over h1 (position)")
    velocity_limit_scale: float = _f(_F(), "|u1| <= scale * eta * qd_max")
    current_limit_scale: float = _f(_F(), "|u| <= scale * i_peak")
    u1_filter_hz: np.ndarray = _f(_J(0.0, True), "low-pass on u1 [Hz], 0 = off")
    u_filter_hz: np.ndarray = _f(_J(0.0, True), "low-pass on u [Hz], 0 = off")
    eso_timing: str = _f(_C(*_TIMING), "aligned (estimate at t_k vs ref at t_k) or Eq. 19 literal")
    eso1_freeze_on_saturation: bool = _f(_B, "hold z12 while the current is limited")
    eso_reference_acceleration: bool = _f(_B, "ESO2 input + eta qdd_ref when feedforward = full")
    n: int = 6
    tick: float = DEFAULT_TICK
    source: str = "<defaults>"


@dataclass(frozen=True)
class ADRC2Config:
    """Second-order ADRC (Fig. 4): position loop straight to current, 3-state ESO, PD law."""

    h0: float = _f(_P, "TD step [s] (= h)")
    h: float = _f(_P, "loop period [s]")
    td_r: np.ndarray = _f(_J(), "feedback TD r [motor rad/s^2]")
    td_reference: bool = _f(_B, "arrange the transition of the command with a TD")
    td_reference_r: np.ndarray = _f(_J(), "command TD r [motor rad/s^2]")
    feedback_position: str = _f(_C(*_FEEDBACK_POS), "ESO input")
    eso: str = _f(_C(*_ESO), "observer type")
    beta01: np.ndarray = _f(_J(), "ESO gain")
    beta02: np.ndarray = _f(_J(), "ESO gain")
    beta03: np.ndarray = _f(_J(), "ESO gain")
    eso_alpha2: np.ndarray = _f(_J(0.0, False, 1.0), "fal exponent, z2 channel")
    eso_alpha3: np.ndarray = _f(_J(0.0, False, 1.0), "fal exponent, z3 channel")
    eso_delta: np.ndarray = _f(_J(), "fal delta of the ESO [motor rad]")
    omega_o: np.ndarray = _f(_J(), "linear ESO bandwidth [rad/s]")
    law: str = _f(_C(*_LAW), "PD law with fal or linear")
    kp: np.ndarray = _f(_J(), "P gain [1/s^2]")
    kd: np.ndarray = _f(_J(), "D gain [1/s]")
    law_alpha1: np.ndarray = _f(_J(0.0, False, 1.0), "fal exponent on the position error")
    law_alpha2: np.ndarray = _f(_J(0.0, False, 1.0), "fal exponent on the velocity error")
    law_delta: np.ndarray = _f(_J(), "fal delta of the PD law")
    zeta: np.ndarray = _f(_J(ZETA_MIN, True), "b0 = zeta k_m / J, >= 0.6")
    b0_inertia: str = _f(_C(*_B0), "J in b0")
    feedforward: str = _f(_C(*_FF), "current feedforward")
    current_limit_scale: float = _f(_F(), "|u| <= scale * i_peak")
    u_filter_hz: np.ndarray = _f(_J(0.0, True), "low-pass on u [Hz], 0 = off")
    eso_timing: str = _f(_C(*_TIMING), "aligned or literal Euler order")
    eso_reference_acceleration: bool = _f(_B, "ESO input + eta qdd_ref when feedforward = full")
    n: int = 6
    tick: float = DEFAULT_TICK
    source: str = "<defaults>"


@dataclass(frozen=True)
class PIConfig:
    """PI baseline (Fig. 8, Eq. 36-38). Velocity-loop output is an acceleration; i = u / b0."""

    h0: float = _f(_P, "TD step [s] (= h2)")
    h1: float = _f(_P, "position loop period [s]")
    h2: float = _f(_P, "velocity loop period [s]")
    td_r: np.ndarray = _f(_J(), "feedback TD r [motor rad/s^2]")
    feedback_position: str = _f(_C(*_FEEDBACK_POS), "position feedback x1")
    feedback_velocity: str = _f(_C(*_FEEDBACK_VEL), "velocity feedback x2")
    beta0: np.ndarray = _f(_J(0.0, True), "position integral gain")
    beta1: np.ndarray = _f(_J(), "position P gain [1/s]")
    beta2: np.ndarray = _f(_J(0.0, True), "velocity integral gain")
    beta3: np.ndarray = _f(_J(), "velocity P gain [1/s] (acceleration per rad/s)")
    int_alpha: np.ndarray = _f(_J(0.0, False, 1.0), "fal exponent of the integral terms (0.25)")
    prop_alpha: np.ndarray = _f(_J(0.0, False, 1.0), "fal exponent of the P terms (0.5)")
    fal_delta: np.ndarray = _f(_J(), "fal delta of all PI terms (1.0)")
    anti_windup: str = _f(_C("clamp", "none"), "integrator anti-windup")
    zeta: np.ndarray = _f(_J(ZETA_MIN, True), "b0 = zeta k_m / J, >= 0.6")
    b0_inertia: str = _f(_C(*_B0), "J in b0")
    feedforward: str = _f(_C(*_FF), "current feedforward (off = the paper's PI)")
    velocity_feedforward: str = _f(_C("velocity", "position", "off"),
                                   "eta qd_ref in u1: every h2 (velocity), held over h1 (position)")
    velocity_limit_scale: float = _f(_F(), "|u1| <= scale * eta * qd_max")
    current_limit_scale: float = _f(_F(), "|i| <= scale * i_peak")
    u1_filter_hz: np.ndarray = _f(_J(0.0, True), "low-pass on u1 [Hz]")
    u_filter_hz: np.ndarray = _f(_J(0.0, True), "low-pass on the current [Hz]")
    n: int = 6
    tick: float = DEFAULT_TICK
    source: str = "<defaults>"


def _tables() -> dict:
    """Gains table -> configuration class of the registered controller kinds, in alphabetical
    order as messages list them (:func:`adrcarm.control.kinds.tables`; imported when used, as
    it imports this module)."""
    from .kinds import tables

    return dict(sorted(tables().items()))


def vff_mode(value) -> str:
    """``velocity_feedforward`` as a mode: ``True`` = ``"velocity"``, ``False`` = ``"off"``."""
    if value is True:
        return "velocity"
    if value is False or value is None:
        return "off"
    return str(value)


def _specs(cls):
    return {f.name: f.metadata["spec"] for f in dataclasses.fields(cls) if "spec" in f.metadata}


def config_keys(kind: str) -> dict[str, dict]:
    """The keys the ``[kind]`` table of a gains file may set (``kind``: ``"adrc"``, ``"adrc2"`` or
    ``"pi"``), each with its specification (``{"kind": "float" | "period" | "joint" | ...}`` and
    its range); the scenario layer checks a controller table's keys against these."""
    tables = _tables()
    if kind not in tables:
        raise ConfigError(None, "kind", kind, f"one of {', '.join(tables)}")
    return _specs(tables[kind])


def _defaults_path():
    return resources.files("adrcarm") / "data" / "controllers.toml"


def defaults_text() -> str:
    """The built-in defaults file (data/controllers.toml), with the reasons behind each value."""
    return _defaults_path().read_text(encoding="utf-8")


def _convert(file, kind, key, value, spec, n, tick):
    k = spec["kind"]
    name = f"{kind}.{key}"
    if k == "bool":
        if not isinstance(value, bool):
            raise ConfigError(file, name, value, "true or false")
        return value
    if k == "choice":
        if key == "velocity_feedforward" and isinstance(value, bool):
            return vff_mode(value)
        if value not in spec["options"]:
            raise ConfigError(file, name, value, f"{did_you_mean(value, spec['options'])}"
                              f"one of {', '.join(map(repr, spec['options']))}")
        return value
    if k in ("float", "period"):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(file, name, value, "a number")
        v = float(value)
        if k == "period":
            if not np.isfinite(v) or v <= 0:
                raise ConfigError(file, name, value,
                                  f"a positive whole multiple of the {tick:g} s tick, finite "
                                  f"(e.g. {tick:g})")
            m = v / tick
            if not np.isfinite(m) or m > 1e9:
                raise ConfigError(file, name, value,
                                  f"a period of at most 1e9 ticks ({1e9 * tick:g} s); a loop "
                                  "that slow does not control anything")
            if abs(m - round(m)) > 1e-6 or round(m) < 1:
                raise ConfigError(file, name, value,
                                  f"a positive whole multiple of the {tick:g} s tick "
                                  f"(e.g. {max(1, round(m)) * tick:g})")
            return round(m) * tick
        if not np.isfinite(v) or v < spec["lo"] or (v == spec["lo"] and not spec["incl"]):
            raise ConfigError(file, name, value, f"a finite number > {spec['lo']:g}")
        return v
    # per-joint array
    if isinstance(value, bool):
        raise ConfigError(file, name, value, f"a number or a list of {n} numbers")
    if isinstance(value, (int, float)):
        arr = np.full(n, float(value))
    elif isinstance(value, list):
        if len(value) != n:
            raise ConfigError(file, name, value, f"a list of exactly {n} numbers (one per joint), "
                                                 f"or a single number for all joints")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            raise ConfigError(file, name, value, f"a list of {n} numbers")
        arr = np.array(value, dtype=float)
    else:
        raise ConfigError(file, name, value, f"a number or a list of {n} numbers")
    lo, incl, hi = spec["lo"], spec["incl"], spec["hi"]
    bad = ~np.isfinite(arr) | (arr < lo) | ((arr == lo) & (not incl))
    if hi is not None:
        bad |= arr > hi
    if np.any(bad):
        rng = (">= " if incl else "> ") + f"{lo:g}" + (f" and <= {hi:g}" if hi is not None else "")
        what = "a gain" if lo == 0 else "a value"
        j = int(np.argmax(bad))
        raise ConfigError(file, name, value,
                          f"{what} {rng} on every joint (joint {j + 1} is {arr[j]:g})")
    arr.setflags(write=False)
    return arr


def load_controller_config(path=None, kind: str = "adrc", tick: float = DEFAULT_TICK, n: int = 6, *,
                           table: dict | None = None):
    """Load and validate a controller configuration.

    Parameters
    ----------
    path : str or Path or None
        A TOML file with a ``[adrc]``, ``[adrc2]`` and/or ``[pi]`` table whose keys override the
        defaults; ``None``: the defaults alone.
    kind : {"adrc", "adrc2", "pi"}
    tick : float
        Simulator tick [s]; every period must be a whole multiple of it.
    n : int
        Number of joints (length of every per-joint list). With ``n < 6`` the per-joint defaults
        of joints 1..n are used.
    table : dict, optional
        Overrides of the ``[kind]`` table given directly (a scenario file's controller table);
        ``path`` then only names the file in messages, and keys are reported as ``<path>.<key>``.

    Returns
    -------
    ADRCConfig or ADRC2Config or PIConfig

    Raises
    ------
    ConfigError
        Unknown kind or key, wrong length, negative gain, period off the tick, unstable ``h beta``.
    """
    tables = _tables()
    if not isinstance(kind, str) or kind not in tables:
        raise ConfigError(path, "kind", kind, f"one of {', '.join(tables)}")
    try:
        tick_ok = not isinstance(tick, bool) and isinstance(tick, (int, float)) and \
            bool(np.isfinite(float(tick))) and 1e-9 <= tick <= 1.0
    except (TypeError, ValueError, OverflowError):
        tick_ok = False
    if not tick_ok:
        raise ConfigError(path, "tick", tick, "the simulator tick, a time in [1e-9, 1] s "
                          f"(e.g. {TICK:g})")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= 64:
        raise ConfigError(path, "n", n, "the number of joints, an integer 1..64")
    if path is not None and not isinstance(path, (str, Path)):
        import os

        if not isinstance(path, os.PathLike):
            raise ConfigError("<load_controller_config>", "path", repr(path),
                              "None (the defaults) or the path of a TOML file")
    cls = tables[kind]
    specs = _specs(cls)
    dpath = _defaults_path()
    defaults = read_toml(dpath)
    raw = dict(defaults.get(kind, {}))
    missing = set(specs) - set(raw)
    if missing:
        raise ConfigError(dpath, kind, sorted(missing), "every key in the defaults file")
    file = dpath
    user = {}
    if table is not None:
        file = path if path is not None else "<table>"
        user = table
        known = specs
        for key in table:
            if key not in known:
                hint = did_you_mean(key, known)
                raise ConfigError(file, f"{kind}.{key}", table[key], f"a known key; {hint}known: {', '.join(known)}")
    elif path is not None:
        file = Path(path)
        data = read_toml(file)
        for top in data:
            if top not in tables:
                raise ConfigError(file, top, data[top], f"a table named one of {', '.join(tables)}")
            if not isinstance(data[top], dict):
                raise ConfigError(file, top, data[top], "a table")
        user = data.get(kind, {})
        for top, table in data.items():  # every table of the file, not only the one asked for
            known = _specs(tables[top])
            for key in table:
                if key not in known:
                    raise ConfigError(file, f"{top}.{key}", table[key],
                                      f"a known key; {did_you_mean(key, known)}known: {', '.join(known)}")
    values = {}
    for key, spec in specs.items():
        src, v = (file, user[key]) if key in user else (dpath, raw[key])
        if src is dpath and isinstance(v, list) and n < len(v):
            v = v[:n]          # defaults are for joints 1..6: a smaller arm takes the first n
        values[key] = _convert(src, kind, key, v, spec, n, tick)
    cfg = cls(**values, n=n, tick=tick, source=str(file))
    _check_first(cfg, file, kind)
    _check_stability(cfg, file, kind)
    _check_ranges(cfg, file, kind)
    return cfg


def _slope(beta, alpha, delta):
    """``beta fal(e, alpha, delta)``'s gain in its linear zone (:func:`fal_slope`)."""
    return np.asarray(beta, float) * fal_slope(alpha, delta)


def _first_bad(mask):
    return int(np.argmax(mask)) + 1


def _check_law(file, key, value, h, k, hname):
    hk = h * k
    bad = hk >= 2.0
    if np.any(bad):
        j = _first_bad(bad)
        raise ConfigError(file, key, value.tolist(),
                          f"{hname} * slope < 2 for a stable sampled P loop (joint {j}: "
                          f"{hname} * {k[j - 1]:g} = {hk[j - 1]:g}); lower the gain below "
                          f"{2.0 / h:g} (well below: h k <= 1 for no oscillation)")


def _check_eso(file, key, value, h, betas, alphas, deltas, hname):
    M = euler_error_matrix(h, betas, alphas, deltas)
    if not np.all(np.isfinite(M)):
        j = _first_bad(~np.all(np.isfinite(M), axis=(1, 2)))
        raise ConfigError(file, key, np.asarray(value).tolist(),
                          f"observer gains whose linear-zone slopes h beta delta^(alpha-1) are "
                          f"finite (they overflow on joint {j}); lower the gains")
    rho = np.max(np.abs(np.linalg.eigvals(M)), axis=-1)
    bad = rho >= 1.0
    if np.any(bad):
        j = _first_bad(bad)
        # which way out: halving the gains helps when they are too high, not when too low
        half = euler_error_matrix(h, [0.5 * np.asarray(b, float) for b in betas], alphas, deltas)
        rho_half = np.max(np.abs(np.linalg.eigvals(half)), axis=-1)
        fix = "lower the gains" if rho_half[j - 1] < rho[j - 1] else \
            "raise the gains (an observer this slow does not converge)"
        raise ConfigError(file, key, np.asarray(value).tolist(),
                          f"a stable Euler ESO at {hname} = {h:g} s: spectral radius of I + h A "
                          f"is {rho[j - 1]:.6g} >= 1 on joint {j} (first order: need 0 < k2 < k1, "
                          f"k1 - k2 < 2, 4 - 2 k1 + k2 > 0 with k1 = h beta, k2 = h^2 beta' "
                          f"delta^(alpha-1)); {fix}")


def _check_pi_integral(file, key, beta_i, beta_p, cfg, h, hname):
    """A PI loop on an integrator, e' = -beta_p e - beta_i int(e), has the characteristic
    polynomial of a first-order ESO (s^2 + beta_p s + beta_i): the same Euler rule applies, on
    the joints that have an integral term (slopes in the linear zone of fal)."""
    on = np.asarray(beta_i) > 0
    if not np.any(on):
        return
    M = euler_error_matrix(h, [np.asarray(beta_p)[on], np.asarray(beta_i)[on]],
                           [np.asarray(cfg.prop_alpha)[on], np.asarray(cfg.int_alpha)[on]],
                           [np.asarray(cfg.fal_delta)[on]] * 2)
    rho = np.max(np.abs(np.linalg.eigvals(M)), axis=-1)
    if np.any(rho >= 1.0):
        j = int(np.flatnonzero(on)[np.argmax(rho >= 1.0)]) + 1
        raise ConfigError(file, key, np.asarray(beta_i).tolist(),
                          f"a stable sampled PI at {hname} = {h:g} s: with the proportional gain, "
                          f"the spectral radius is {rho.max():.3f} >= 1 on joint {j} (need "
                          f"h^2 beta_i < h beta_p, h beta_p - h^2 beta_i < 2, 4 - 2 h beta_p + "
                          f"h^2 beta_i > 0 in the linear zone of fal); lower it")


def _check_stability(cfg, file, kind):
    if kind in ("adrc", "pi"):
        if abs(cfg.h0 - cfg.h2) > 1e-12:
            raise ConfigError(file, f"{kind}.h0", cfg.h0, f"equal to h2 = {cfg.h2:g} (the TD runs "
                                                          "once per velocity-loop sample)")
        m = cfg.h1 / cfg.h2
        if abs(m - round(m)) > 1e-6:
            raise ConfigError(file, f"{kind}.h1", cfg.h1, f"a whole multiple of h2 = {cfg.h2:g}")
    else:
        if abs(cfg.h0 - cfg.h) > 1e-12:
            raise ConfigError(file, f"{kind}.h0", cfg.h0, f"equal to h = {cfg.h:g}")
    if kind == "adrc":
        if cfg.eso == "nonlinear":
            _check_eso(file, "adrc.beta02", cfg.beta02, cfg.h1, [cfg.beta01, cfg.beta02],
                       [1.0, cfg.eso1_alpha], [1.0, cfg.eso1_delta], "h1")
            _check_eso(file, "adrc.beta04", cfg.beta04, cfg.h2, [cfg.beta03, cfg.beta04],
                       [1.0, cfg.eso2_alpha], [1.0, cfg.eso2_delta], "h2")
        elif cfg.eso == "linear_euler":
            _check_eso(file, "adrc.omega_o1", cfg.omega_o1, cfg.h1, bandwidth_gains(cfg.omega_o1, 1),
                       None, None, "h1")
            _check_eso(file, "adrc.omega_o2", cfg.omega_o2, cfg.h2, bandwidth_gains(cfg.omega_o2, 1),
                       None, None, "h2")
        a = cfg.law_alpha if cfg.law == "nonlinear" else np.ones(cfg.n)
        k1 = _slope(cfg.beta1, a, cfg.law_delta)
        k2 = _slope(cfg.beta2, a, cfg.law_delta)
        _check_law(file, "adrc.beta1", cfg.beta1, cfg.h1, k1, "h1")
        _check_law(file, "adrc.beta2", cfg.beta2, cfg.h2, k2, "h2")
        if cfg.eso != "linear_exact":
            if cfg.eso == "nonlinear":
                b1, b2 = cfg.beta01, cfg.beta03
            else:
                b1, b2 = 2 * cfg.omega_o1, 2 * cfg.omega_o2
            for key, val, h, bo, k, hn, on in (("adrc.beta1", cfg.beta1, cfg.h1, b1, k1, "h1", "beta01"),
                                               ("adrc.beta2", cfg.beta2, cfg.h2, b2, k2, "h2", "beta03")):
                s = h * (bo + k)
                if np.any(s >= 2.0):
                    j = _first_bad(s >= 2.0)
                    raise ConfigError(file, key, val.tolist(),
                                      f"{hn} ({on} + slope) < 2: the law feeds the ESO estimate back "
                                      f"into the Euler observer, whose pole 1 - {hn} ({on} + slope) "
                                      f"is {1 - s[j - 1]:g} <= -1 on joint {j}; lower the gain")
    elif kind == "pi":
        _check_law(file, "pi.beta1", cfg.beta1, cfg.h1,
                   _slope(cfg.beta1, cfg.prop_alpha, cfg.fal_delta), "h1")
        _check_law(file, "pi.beta3", cfg.beta3, cfg.h2,
                   _slope(cfg.beta3, cfg.prop_alpha, cfg.fal_delta), "h2")
        _check_pi_integral(file, "pi.beta0", cfg.beta0, cfg.beta1, cfg, cfg.h1, "h1")
        _check_pi_integral(file, "pi.beta2", cfg.beta2, cfg.beta3, cfg, cfg.h2, "h2")
    else:
        h = cfg.h
        if cfg.eso == "nonlinear":
            _check_eso(file, "adrc2.beta03", cfg.beta03, h, [cfg.beta01, cfg.beta02, cfg.beta03],
                       [1.0, cfg.eso_alpha2, cfg.eso_alpha3], [1.0, cfg.eso_delta, cfg.eso_delta], "h")
        elif cfg.eso == "linear_euler":
            _check_eso(file, "adrc2.omega_o", cfg.omega_o, h, bandwidth_gains(cfg.omega_o, 2),
                       None, None, "h")
        if cfg.law == "nonlinear":
            kp = _slope(cfg.kp, cfg.law_alpha1, cfg.law_delta)
            kd = _slope(cfg.kd, cfg.law_alpha2, cfg.law_delta)
        else:
            kp, kd = cfg.kp, cfg.kd
        # sampled double integrator x+ = Phi x + Gam u, u = -kp x1 - kd x2
        rho = []
        for j in range(cfg.n):
            A = np.array([[1 - h * h / 2 * kp[j], h - h * h / 2 * kd[j]], [-h * kp[j], 1 - h * kd[j]]])
            rho.append(np.max(np.abs(np.linalg.eigvals(A))))
        rho = np.array(rho)
        if np.any(rho >= 1.0):
            j = _first_bad(rho >= 1.0)
            fix = "lower kp/kd" if h * max(kd[j - 1], h * kp[j - 1]) > 0.5 else \
                "raise kp/kd (a loop this slow does not converge)"
            raise ConfigError(file, "adrc2.kp", cfg.kp.tolist(),
                              f"a PD law that stabilises the sampled double integrator at h = {h:g}"
                              f" s (spectral radius {rho[j - 1]:.6g} on joint {j}); {fix}")


# ---------------------------------------------------------------------- further rules
def _where_from(cfg, key, file):
    return file


def _lower_law(file, key, value, h, k, hname):
    """``h k >= HK_MIN``: a P law that corrects at least 0.1 % of its error per sample."""
    hk = h * np.asarray(k, float)
    bad = hk < HK_MIN
    if np.any(bad):
        j = _first_bad(bad)
        raise ConfigError(file, key, np.asarray(value).tolist(),
                          f"{hname} * slope >= {HK_MIN:g} (joint {j}: {hname} * {k[j - 1]:g} = "
                          f"{hk[j - 1]:.3g}): a loop this slow has a time constant beyond "
                          f"{1 / HK_MIN:g} samples ({h / HK_MIN:g} s) and does not control the "
                          f"joint; raise the gain to at least {HK_MIN / h:g}")


def _lower_eso(file, key, value, h, betas, alphas, deltas, hname):
    M = euler_error_matrix(h, betas, alphas, deltas)
    rho = np.max(np.abs(np.linalg.eigvals(M)), axis=-1)
    bad = rho > RHO_MAX
    if np.any(bad):
        j = _first_bad(bad)
        raise ConfigError(file, key, np.asarray(value).tolist(),
                          f"an observer that converges: the spectral radius of I + h A at "
                          f"{hname} = {h:g} s is {rho[j - 1]:.6f} on joint {j}, > {RHO_MAX:g} "
                          f"(its error shrinks by less than {HK_MIN:.1%} per sample); raise the "
                          "gains")


def _check_exact_eso(file, key, w, h, hname):
    """A bandwidth beyond the Nyquist rate pi / h cannot be observed from samples at h."""
    w = np.asarray(w, float)
    bad = w * h >= np.pi
    if np.any(bad):
        j = _first_bad(bad)
        raise ConfigError(file, key, w.tolist(),
                          f"an observer bandwidth below the Nyquist rate pi / {hname} = "
                          f"{np.pi / h:g} rad/s (joint {j}: {w[j - 1]:g} rad/s); it cannot "
                          "observe faster than it samples")
    bad = w * h < HK_MIN
    if np.any(bad):
        j = _first_bad(bad)
        raise ConfigError(file, key, w.tolist(),
                          f"an observer bandwidth of at least {HK_MIN / h:g} rad/s ({hname} omega >="
                          f" {HK_MIN:g}; joint {j}: {w[j - 1]:g}): slower it does not observe")


def _check_filter(file, key, f_hz, h, loop_k, hname, loop):
    """A first-order low-pass inside a loop: cut-off below the Nyquist rate of its period, and
    ``2 pi f >= k`` (the loop's bandwidth), i.e. at most 45 deg of phase lag at crossover."""
    f = np.asarray(f_hz, float)
    on = f > 0
    if not np.any(on):
        return
    nyq = 0.5 / h
    bad = on & (f >= nyq)
    if np.any(bad):
        j = _first_bad(bad)
        raise ConfigError(file, key, f.tolist(),
                          f"0 (off) or a cut-off below the Nyquist frequency 1 / (2 {hname}) = "
                          f"{nyq:g} Hz of the loop that runs it (joint {j}: {f[j - 1]:g} Hz)")
    w = 2 * np.pi * f
    k = np.asarray(loop_k, float)
    bad = on & (w < k)
    if np.any(bad):
        j = _first_bad(bad)
        raise ConfigError(file, key, f.tolist(),
                          f"0 (off) or a cut-off 2 pi f at or above the {loop} loop's bandwidth "
                          f"{k[j - 1]:g} rad/s (>= {k[j - 1] / (2 * np.pi):.4g} Hz on joint {j}, "
                          f"got {f[j - 1]:g} Hz): a slower filter inside the loop adds more than "
                          "45 deg of phase lag at crossover")


#: fal's linear zone |e| < delta [motor rad or motor rad/s]: below 1e-9 (a thirtieth of a count
#: of a 32-bit encoder) or above 1e3 (160 motor turns) the zone means nothing.
DELTA_RANGE = (1e-9, 1e3)
#: The TD of Eq. 18: r h0 (its linear-zone speed) between 1 motor rad/s and 1e9 motor rad/s;
#: above, fhan's sqrt(d (d + 8 |y|)) with d = r h0^2 approaches overflow, and no motor is that fast.
TD_RH_RANGE = (1.0, 1e9)


def _check_first(cfg, file, kind):
    """Checks whose failure would make the stability rules below overflow: bandwidths above the
    Nyquist rate (their squares and cubes enter the Euler matrices) and fal deltas."""
    if kind == "adrc":
        _check_exact_eso(file, "adrc.omega_o1", cfg.omega_o1, cfg.h1, "h1")
        _check_exact_eso(file, "adrc.omega_o2", cfg.omega_o2, cfg.h2, "h2")
    elif kind == "adrc2":
        _check_exact_eso(file, "adrc2.omega_o", cfg.omega_o, cfg.h, "h")
    for f in dataclasses.fields(cfg):
        if f.name.endswith("delta"):
            d = np.asarray(getattr(cfg, f.name), float)
            bad = (d < DELTA_RANGE[0]) | (d > DELTA_RANGE[1])
            if np.any(bad):
                j = _first_bad(bad)
                raise ConfigError(file, f"{kind}.{f.name}", d.tolist(),
                                  f"a fal delta in [{DELTA_RANGE[0]:g}, {DELTA_RANGE[1]:g}] "
                                  f"(joint {j}: {d[j - 1]:g}): the width of fal's linear zone, in "
                                  "motor rad (or rad/s); Eq. 16-20 use h1, h2 and 1.0")


def _check_ranges(cfg, file, kind):
    """The rules of docs/controllers.md beyond the Euler limits: loops that act (lower bounds),
    a b0 that still means what the gains say, limits that can act, filters inside Nyquist."""
    n = cfg.n
    zeta = np.asarray(cfg.zeta, float)
    if np.any(zeta > ZETA_MAX):
        j = _first_bad(zeta > ZETA_MAX)
        raise ConfigError(file, f"{kind}.zeta", zeta.tolist(),
                          f"a value in [{ZETA_MIN:g}, {ZETA_MAX:g}] (joint {j}: {zeta[j - 1]:g}): "
                          f"b0 = zeta k_m / J, so the loops' true gain is beta / zeta; Table 2 "
                          "uses 0.95-0.99")
    if kind in ("adrc", "pi"):
        a = (cfg.law_alpha if cfg.law == "nonlinear" else np.ones(n)) if kind == "adrc" \
            else cfg.prop_alpha
        d = cfg.law_delta if kind == "adrc" else cfg.fal_delta
        k1 = _slope(cfg.beta1, a, d)
        kv_name = "beta2" if kind == "adrc" else "beta3"
        kv = _slope(getattr(cfg, kv_name), a, d)
        _lower_law(file, f"{kind}.beta1", cfg.beta1, cfg.h1, k1, "h1")
        _lower_law(file, f"{kind}.{kv_name}", getattr(cfg, kv_name), cfg.h2, kv, "h2")
        # cascade: the velocity loop's true bandwidth kv / zeta must not fall below the
        # position loop's (docs/controllers.md: the position loop a decade below)
        bad = kv / zeta < k1
        if np.any(bad):
            j = _first_bad(bad)
            raise ConfigError(file, f"{kind}.zeta", zeta.tolist(),
                              f"zeta <= {kv_name} / beta1 = {kv[j - 1] / k1[j - 1]:.4g} on joint "
                              f"{j} (got {zeta[j - 1]:g}): the velocity loop's true bandwidth "
                              f"{kv_name} / zeta = {kv[j - 1] / zeta[j - 1]:.4g} 1/s must stay above "
                              f"the position loop's {k1[j - 1]:g} 1/s, or the cascade inverts "
                              "(docs/controllers.md puts the position loop a decade below)")
        s = float(cfg.velocity_limit_scale)
        if not 1.0 <= s <= VELOCITY_LIMIT_SCALE_MAX:
            raise ConfigError(file, f"{kind}.velocity_limit_scale", s,
                              f"a value in [1, {VELOCITY_LIMIT_SCALE_MAX:g}]: |u1| <= scale eta "
                              "qd_max; below 1 the loop cannot command the joint speeds a "
                              "reference may use (they are checked against qd_max), above "
                              f"{VELOCITY_LIMIT_SCALE_MAX:g} the simulator's runaway check "
                              f"(max_speed_factor = {VELOCITY_LIMIT_SCALE_MAX:g}) acts first")
        _check_filter(file, f"{kind}.u1_filter_hz", cfg.u1_filter_hz, cfg.h1, k1, "h1", "position")
        _check_filter(file, f"{kind}.u_filter_hz", cfg.u_filter_hz, cfg.h2, kv, "h2", "velocity")
    if kind == "adrc":
        # every observer gain is checked, also those of the observer type not selected: a file
        # that switches `eso` must not start from nonsense
        if cfg.eso != "nonlinear":
            _check_eso(file, "adrc.beta02", cfg.beta02, cfg.h1, [cfg.beta01, cfg.beta02],
                       [1.0, cfg.eso1_alpha], [1.0, cfg.eso1_delta], "h1")
            _check_eso(file, "adrc.beta04", cfg.beta04, cfg.h2, [cfg.beta03, cfg.beta04],
                       [1.0, cfg.eso2_alpha], [1.0, cfg.eso2_delta], "h2")
        _lower_eso(file, "adrc.beta02", cfg.beta02, cfg.h1, [cfg.beta01, cfg.beta02],
                   [1.0, cfg.eso1_alpha], [1.0, cfg.eso1_delta], "h1")
        _lower_eso(file, "adrc.beta04", cfg.beta04, cfg.h2, [cfg.beta03, cfg.beta04],
                   [1.0, cfg.eso2_alpha], [1.0, cfg.eso2_delta], "h2")
        _check_exact_eso(file, "adrc.omega_o1", cfg.omega_o1, cfg.h1, "h1")
        _check_exact_eso(file, "adrc.omega_o2", cfg.omega_o2, cfg.h2, "h2")
        if cfg.eso != "linear_euler":
            _check_eso(file, "adrc.omega_o1", cfg.omega_o1, cfg.h1,
                       bandwidth_gains(cfg.omega_o1, 1), None, None, "h1")
            _check_eso(file, "adrc.omega_o2", cfg.omega_o2, cfg.h2,
                       bandwidth_gains(cfg.omega_o2, 1), None, None, "h2")
        _lower_eso(file, "adrc.omega_o1", cfg.omega_o1, cfg.h1,
                   bandwidth_gains(cfg.omega_o1, 1), None, None, "h1")
        _lower_eso(file, "adrc.omega_o2", cfg.omega_o2, cfg.h2,
                   bandwidth_gains(cfg.omega_o2, 1), None, None, "h2")
        _check_exact_eso(file, "adrc.omega_o1", cfg.omega_o1, cfg.h1, "h1")
        _check_exact_eso(file, "adrc.omega_o2", cfg.omega_o2, cfg.h2, "h2")
    if kind == "adrc2":
        h = cfg.h
        b3 = [cfg.beta01, cfg.beta02, cfg.beta03]
        a3 = [1.0, cfg.eso_alpha2, cfg.eso_alpha3]
        d3 = [1.0, cfg.eso_delta, cfg.eso_delta]
        if cfg.eso != "nonlinear":
            _check_eso(file, "adrc2.beta03", cfg.beta03, h, b3, a3, d3, "h")
        _lower_eso(file, "adrc2.beta03", cfg.beta03, h, b3, a3, d3, "h")
        _check_exact_eso(file, "adrc2.omega_o", cfg.omega_o, h, "h")
        if cfg.eso != "linear_euler":
            _check_eso(file, "adrc2.omega_o", cfg.omega_o, h, bandwidth_gains(cfg.omega_o, 2),
                       None, None, "h")
        _lower_eso(file, "adrc2.omega_o", cfg.omega_o, h, bandwidth_gains(cfg.omega_o, 2),
                   None, None, "h")
        _check_exact_eso(file, "adrc2.omega_o", cfg.omega_o, h, "h")
        if cfg.law == "nonlinear":
            kp = _slope(cfg.kp, cfg.law_alpha1, cfg.law_delta)
            kd = _slope(cfg.kd, cfg.law_alpha2, cfg.law_delta)
        else:
            kp, kd = np.asarray(cfg.kp, float), np.asarray(cfg.kd, float)
        rho = np.array([np.max(np.abs(np.linalg.eigvals(np.array(
            [[1 - h * h / 2 * kp[j], h - h * h / 2 * kd[j]], [-h * kp[j], 1 - h * kd[j]]]))))
            for j in range(n)])
        if np.any(rho > RHO_MAX):
            j = _first_bad(rho > RHO_MAX)
            raise ConfigError(file, "adrc2.kp", np.asarray(cfg.kp).tolist(),
                              f"a PD law whose sampled loop converges: spectral radius "
                              f"{rho[j - 1]:.6f} > {RHO_MAX:g} on joint {j} (the error shrinks by "
                              f"less than {HK_MIN:.1%} per sample); raise kp/kd")
        _check_filter(file, "adrc2.u_filter_hz", cfg.u_filter_hz, h, kd, "h", "position")
    s = float(cfg.current_limit_scale)
    if not 0.1 <= s <= 1.0:
        raise ConfigError(file, f"{kind}.current_limit_scale", s,
                          "a value in [0.1, 1]: |u| <= scale i_peak; above 1 the drive clips a "
                          "current the observers believe was applied (windup), below 0.1 the "
                          "drive cannot deliver its rated torque (i_peak is ~3x rated)")
    for key in ("td_r", "td_reference_r"):
        if hasattr(cfg, key):
            r = np.asarray(getattr(cfg, key), float)
            rh = r * cfg.h0
            bad = (rh < TD_RH_RANGE[0]) | (rh > TD_RH_RANGE[1])
            if np.any(bad):
                j = _first_bad(bad)
                raise ConfigError(file, f"{kind}.{key}", r.tolist(),
                                  f"r h0 in [{TD_RH_RANGE[0]:g}, {TD_RH_RANGE[1]:g}] motor rad/s "
                                  f"(joint {j}: r h0 = {rh[j - 1]:.3g}): beyond the speed r h0 the "
                                  "TD lags a ramp of slope c by c^2 / (2 r), and above 1e9 no "
                                  "motor is that fast; Table 2's reading r = 1e6 gives r h0 = 200")


def check_config_kind(config, expected) -> None:
    """Refuse a configuration of the wrong kind before a controller uses it.

    Parameters
    ----------
    config : object
        What the caller passed as the configuration.
    expected : str or type
        ``"adrc"``, ``"adrc2"``, ``"pi"`` or the dataclass itself.

    Raises
    ------
    ConfigError
        ``config`` is ``None``, a dict, or a configuration of another kind; the message says how
        to build the right one.
    """
    tables = _tables()
    cls = tables[expected] if isinstance(expected, str) else expected
    kind = next(k for k, c in tables.items() if c is cls)
    if isinstance(config, cls):
        return
    other = next((k for k, c in tables.items() if isinstance(config, c)), None)
    got = f"a {type(config).__name__} (kind {other!r})" if other else \
        (None if config is None else f"a {type(config).__name__}")
    article = "an" if cls.__name__[0] in "AEIOU" else "a"
    raise ConfigError(getattr(config, "source", None), "config", got,
                      f"{article} {cls.__name__}, from load_controller_config(path_or_None, "
                      f"{kind!r}, tick, n)")


def check_config_for_robot(config, robot, reference=None, tick=None) -> None:
    """Rules that need the (nominal) robot or the reference as well as the configuration.

    * ``config.n == robot.n`` (and ``reference.n``);
    * ``tick``, if given, equals ``config.tick``;
    * with a reference: the feedback TD keeps up with the fastest motor speed of the reference,
      ``r h0 >= max |eta qd_ref|`` (docs/controllers.md: in its linear zone below ``r h0`` the TD
      is dead-beat; beyond it, it lags a ramp of slope ``c`` by ``c^2 / (2 r)``).

    Raises
    ------
    ConfigError
    """
    src = getattr(config, "source", None)
    n = int(getattr(robot, "n", -1))
    if config.n != n:
        raise ConfigError(src, "n", config.n, f"{n}, the number of joints of robot "
                          f"{getattr(robot, 'name', '?')} (load_controller_config(..., n={n}))")
    if tick is not None and abs(float(tick) - config.tick) > 1e-12 * max(1.0, config.tick):
        raise ConfigError(src, "tick", tick, f"the configuration's tick {config.tick:g} s (load it "
                          f"with tick={tick:g})")
    if reference is None:
        return
    if reference.n != n:
        raise ConfigError("reference", "q", f"(N, {reference.n})", f"(N, {n}) for robot "
                          f"{getattr(robot, 'name', '?')}")
    vmax = np.asarray(robot.drives.eta, float) * np.max(np.abs(reference.qd), axis=0)
    for key in ("td_r", "td_reference_r"):
        if key == "td_reference_r" and not getattr(config, "td_reference", False):
            continue
        r = np.asarray(getattr(config, key, np.inf), float)
        bad = r * config.h0 < vmax
        if np.any(bad):
            j = _first_bad(bad)
            raise ConfigError(src, key, r.tolist(),
                              f"r >= max |eta qd_ref| / h0 = {vmax[j - 1] / config.h0:.4g} motor "
                              f"rad/s^2 on joint {j}: the TD must follow the reference's fastest "
                              f"motor speed {vmax[j - 1]:.4g} rad/s in its linear zone (r h0), or "
                              "it lags by c^2 / (2 r)")
