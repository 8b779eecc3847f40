"""Controller configuration: frozen dataclasses, TOML loading, validation at the edge.

``load_controller_config(path_or_None, kind, tick=TICK, n=6)`` reads the defaults (Table 2 in
motor units, with the documented interpretations) from ``adrcarm/data/controllers.toml`` and
overlays the ``[kind]`` table of ``path`` if given. ``kind`` is ``"adrc"`` (cascade ADRC, Eq.
19-20), ``"adrc2"`` (second-order ADRC, Fig. 4) or ``"pi"`` (Fig. 8, Eq. 36-38).

Every per-joint value may be written as a scalar (all joints) or a list of ``n`` numbers. All are
validated once here and raise :class:`~adrcarm.errors.ConfigError` naming the file, the key, the
value and what would be right; the sampled-loop stability rules a loaded configuration must pass
are those of :mod:`adrcarm.control.rules`.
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
from .rules import (
    HK_MIN,
    RHO_MAX,
    ZETA_MAX,
    ZETA_MIN,
    check_rules,
    first_bad_joint,
)

__all__ = ["CurrentFilterConfig", "ADRCConfig", "ADRC2Config", "PIConfig", "IndustrialConfig", "load_controller_config", "DEFAULT_TICK",
           "config_keys", "check_config_kind", "current_filter", "CURRENT_FILTER_KEYS", "check_config_for_robot", "ZETA_MIN", "ZETA_MAX", "HK_MIN",
           "RHO_MAX"]

#: the simulator tick (:data:`adrcarm.tick.TICK`), every config's default
DEFAULT_TICK = TICK

# kinds of fields: ("joint", lo, lo_inclusive) per-joint arrays; ("period",); ("float", lo, incl);
# ("bool",); ("choice", options)


def _J(lo=0.0, incl=False, hi=None, what=None):
    spec = {"kind": "joint", "lo": lo, "incl": incl, "hi": hi}
    if what:
        spec["what"] = what           # what the message calls a value (default: a gain)
    return spec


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
# the current-command filter's keys
_HZ = _J(0.0, True, what="a frequency [Hz] (0 = off)")
_DEPTH = _J(0.0, False, 1.0, what="a notch depth, its linear gain at the centre,")
_WIDTH = _J(what="a notch bandwidth [Hz]")


@dataclass(frozen=True)
class CurrentFilterConfig:
    """The current-command filter's keys, shared by every kind that filters its current command
    (ADRC, PI, industrial): a second-order low-pass and two biquad notches per joint, each off at 0
    (:func:`current_filter`, docs/controllers.md). A base class, so its fields come first."""

    lowpass_hz: np.ndarray = _f(_HZ, "2nd-order low-pass on the current command [Hz], 0 = off")
    notch1_hz: np.ndarray = _f(_HZ, "notch 1 centre on the current command [Hz], 0 = off")
    notch1_depth: np.ndarray = _f(_DEPTH, "notch 1 gain at its centre, 0 < depth <= 1 (linear)")
    notch1_width: np.ndarray = _f(_WIDTH, "notch 1 bandwidth [Hz] (2 zeta f0)")
    notch2_hz: np.ndarray = _f(_HZ, "notch 2 centre [Hz], 0 = off")
    notch2_depth: np.ndarray = _f(_DEPTH, "notch 2 gain at its centre (linear)")
    notch2_width: np.ndarray = _f(_WIDTH, "notch 2 bandwidth [Hz]")


@dataclass(frozen=True)
class ADRCConfig(CurrentFilterConfig):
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
class PIConfig(CurrentFilterConfig):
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


@dataclass(frozen=True)
class IndustrialConfig(CurrentFilterConfig):
    """The industrial cascade (not the paper's): P position loop, linear PI velocity loop with
    anti-windup, velocity and current feedforward from the nominal model, the current filter.

    ``u1 = sat(kp (q_m - y) + eta qd_ref)`` [motor rad/s] every h1 (the reference speed added every
    h2), ``u = kv (e + (1/ti) int e)`` [motor rad/s^2] with ``e = u1 - x2`` every h2,
    ``i = sat(F(u / b0 + u_ff))`` [A]: the PI cascade's tasks (Eq. 37-38) with linear laws
    (:meth:`as_pi`)."""

    h0: float = _f(_P, "TD step [s] (= h2)")
    h1: float = _f(_P, "position loop period [s]")
    h2: float = _f(_P, "velocity loop period [s]")
    td_r: np.ndarray = _f(_J(), "feedback TD r [motor rad/s^2]")
    feedback_position: str = _f(_C(*_FEEDBACK_POS), "position feedback")
    feedback_velocity: str = _f(_C(*_FEEDBACK_VEL), "velocity feedback x2")
    kp: np.ndarray = _f(_J(), "position P gain [1/s]")
    kv: np.ndarray = _f(_J(), "velocity P gain [1/s] (acceleration per rad/s; current kv e / b0)")
    ti: np.ndarray = _f(_J(what="an integral time [s]"), "velocity integral time [s] (gain kv / ti)")
    anti_windup: str = _f(_C("clamp", "none"), "velocity integrator anti-windup")
    zeta: np.ndarray = _f(_J(ZETA_MIN, True), "b0 = zeta k_m / J, >= 0.6")
    b0_inertia: str = _f(_C(*_B0), "J in b0")
    feedforward: str = _f(_C(*_FF), "current feedforward of the nominal model")
    velocity_feedforward: str = _f(_C("velocity", "position", "off"),
                                   "eta qd_ref in u1: every h2 (velocity), held over h1 (position)")
    velocity_limit_scale: float = _f(_F(), "|u1| <= scale * eta * qd_max")
    current_limit_scale: float = _f(_F(), "|i| <= scale * i_peak")
    n: int = 6
    tick: float = DEFAULT_TICK
    source: str = "<defaults>"

    def as_pi(self) -> PIConfig:
        """The same controller as a :class:`PIConfig`: ``beta1 = kp``, ``beta3 = kv``, ``beta2 =
        kv / ti``, no position integral, every fal exponent 1 (``fal(e, 1, delta) = e``: linear
        laws), no first-order output filters. The one mapping the controller and the linear
        models read."""
        ones = np.ones(self.n)
        same = {f.name: getattr(self, f.name) for f in dataclasses.fields(PIConfig)
                if hasattr(self, f.name)}
        return PIConfig(**{**same, "beta0": np.zeros(self.n), "beta1": self.kp,
                           "beta2": np.asarray(self.kv) / np.asarray(self.ti), "beta3": self.kv,
                           "int_alpha": ones, "prop_alpha": ones, "fal_delta": ones,
                           "u1_filter_hz": np.zeros(self.n), "u_filter_hz": np.zeros(self.n)})


#: the keys of the current-command filter (ADRC and PI tables), in the order of its sections
CURRENT_FILTER_KEYS = tuple(f.name for f in dataclasses.fields(CurrentFilterConfig))


def current_filter(cfg):
    """``(on, coef)``: whether ``cfg`` filters its current command (any joint with a low-pass or a
    notch), and the ``(n, 3, 5)`` biquad coefficients at the velocity-loop period ``h2``
    (:func:`adrcarm.control.primitives.current_filter_coefficients`), the one source the
    controllers and the linear models read. The filter acts on the current command (feedback plus
    feedforward) before its limit."""
    from .primitives import current_filter_coefficients

    coef = current_filter_coefficients(
        cfg.h2, cfg.lowpass_hz, (cfg.notch1_hz, cfg.notch2_hz), (cfg.notch1_depth, cfg.notch2_depth),
        (cfg.notch1_width, cfg.notch2_width), n=cfg.n)
    on = bool(np.any(np.asarray(cfg.lowpass_hz) > 0) or np.any(np.asarray(cfg.notch1_hz) > 0)
              or np.any(np.asarray(cfg.notch2_hz) > 0))
    return on, coef


def _tables() -> dict:
    """Gains table -> configuration class of the registered controller kinds
    (:func:`adrcarm.control.kinds.tables`), in alphabetical order as messages list them."""
    from . import kinds

    return dict(sorted(kinds.tables().items()))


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
        what = spec.get("what") or ("a gain" if lo == 0 else "a value")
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
    check_rules(cfg, file, kind)
    return cfg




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
            j = first_bad_joint(bad)
            raise ConfigError(src, key, r.tolist(),
                              f"r >= max |eta qd_ref| / h0 = {vmax[j - 1] / config.h0:.4g} motor "
                              f"rad/s^2 on joint {j}: the TD must follow the reference's fastest "
                              f"motor speed {vmax[j - 1]:.4g} rad/s in its linear zone (r h0), or "
                              "it lags by c^2 / (2 r)")
