"""One closed-loop run of the paper's circle: plant preset, nominal model, controller, metrics.

A :class:`Scenario` is a small frozen description (picklable, so runs go to worker processes);
:func:`run_scenario` builds everything from it and returns a :class:`Run` with the
:class:`~adrcarm.sim.SimResult` and its metrics. The plant presets and the controller's nominal
model are documented in docs/plant.md; nothing here is tuned per controller.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .. import metrics as M
from ..errors import ConfigError
from ..plant import Plant, PlantConfig, SensorConfig, loads
from ..robot import load_robot
from ..sim import SimOptions, SimResult, simulate
from ..traj import Circle, PAPER_A, PAPER_B, PAPER_C, joint_reference, paper_circle

TICK = 2e-4

#: Controllers a scenario can name. "pi+ff" is the paper's PI given the same velocity and current
#: feedforward as the ADRC: it separates what the feedforward buys from what the observers buy.
#: "adrc-leso" is the cascade ADRC with linear, exactly discretised observers (bandwidths of the
#: controllers TOML) in place of the Table 2 fal observers: the linear variant beyond the paper.
CONTROLLERS = ("adrc", "pi", "pi+ff", "adrc-leso", "adrc2")
PLANTS = ("paper", "rigid")

#: The controller's nominal model against the plant's true one on the "paper" plant: what an
#: identification of an arm of this class typically misses (docs/plant.md). Assumptions.
PAPER_MODEL_ERROR = {"mass_scale": 0.9, "inertia_scale": 0.9, "friction_scale": 0.8}


def plant_config(kind: str, seed: int = 0) -> PlantConfig:
    """The plant presets (docs/plant.md).

    ``"paper"``: what a real arm of this class has and the paper does not give -- elastic gears
    (stiffness from jr605.toml), friction with stiction, a 1 kHz current loop saturating at the
    peak current, 17-bit motor encoders, one tick of computation delay (a command acts one tick
    after the sample it was computed from), and 0.01 A of noise on the current reference. ``"rigid"``: the ideal contrast -- rigid gears, ideal
    current loop, exact unquantised encoders without delay (friction stays: it is part of Eq. 4).
    """
    if kind == "paper":
        return PlantConfig(elastic=True, current_loop=True, friction=True,
                           sensors=SensorConfig(quantize=True, delay_ticks=0, seed=seed),
                           command_delay_ticks=1, current_noise_std=0.01)
    if kind == "rigid":
        return PlantConfig(elastic=False, current_loop=False, friction=True,
                           sensors=SensorConfig(quantize=False, delay_ticks=0, seed=seed))
    raise ConfigError(None, "plant", kind, f"one of {', '.join(PLANTS)}")


@dataclass(frozen=True)
class Disturbance:
    """A rectangular joint-side load-torque pulse ``torque`` [N m] from ``t0`` for ``width`` s."""

    t0: float
    width: float
    torque: tuple[float, ...]


@dataclass(frozen=True)
class Scenario:
    """Everything that defines one run.

    Attributes
    ----------
    controller : one of :data:`CONTROLLERS`.
    plant : one of :data:`PLANTS`.
    w : angular speed about the circle centre at cruise [rad/s].
    cycles, dwell : revolutions, rest at A between them [s].
    payload_mass : the *plant's* payload [kg] (None: the robot file's); the controller's model
        keeps the file's payload.
    plant_friction_scale : the plant's friction times this (the model keeps its own).
    model_mass_scale : the controller's nominal masses and inertias times this (None: the
        preset's default identification error).
    disturbance : a load-torque pulse on the plant.
    controller_config : a TOML file overriding controller gains (``[adrc]``, ``[pi]`` tables).
    record_every : record one tick in this many.
    seed : noise seed.
    label : free name (robustness case).
    """

    controller: str = "adrc"
    plant: str = "paper"
    w: float = 2.0
    cycles: int = 1
    dwell: float = 0.5
    payload_mass: float | None = None
    plant_friction_scale: float = 1.0
    model_mass_scale: float | None = None
    disturbance: Disturbance | None = None
    controller_config: str | None = None
    robot: str = "jr605"
    record_every: int = 1
    seed: int = 0
    label: str = ""

    def key(self) -> str:
        """A file-friendly name that identifies the run: readable fields, plus a short hash of
        every other field that differs from its default (so two different runs never share it)."""
        parts = [self.plant, self.controller, f"w{self.w:g}"]
        if self.cycles > 1:
            parts.append(f"{self.cycles}cycles")
        if self.label:
            parts.append(self.label)
        named = {"plant", "controller", "w", "cycles", "label"}
        default = Scenario()
        rest = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.name not in named and getattr(self, f.name) != getattr(default, f.name)
                and f.name not in _KEY_NEUTRAL}
        if rest:
            parts.append(hashlib.sha1(repr(sorted(rest.items())).encode()).hexdigest()[:8])
        return "_".join(p.replace("+", "") for p in parts)


#: fields that change how a run is recorded or named, not what is simulated
_KEY_NEUTRAL = {"record_every"}


@dataclass
class Run:
    """A scenario, its result and its metrics (plain floats and lists, JSON-able)."""

    scenario: Scenario
    result: SimResult
    metrics: dict = field(default_factory=dict)


# ---------------------------------------------------------------------- building blocks
@lru_cache(maxsize=8)
def _robot(name: str):
    return load_robot(name)


@lru_cache(maxsize=16)
def circle_reference(robot_name: str, w: float, cycles: int, dwell: float):
    """The paper's circle (A -> B -> C -> A, clockwise seen from above) and its joint reference."""
    cart = paper_circle(w, cycles=cycles, dwell=dwell, dt=TICK)
    ref = joint_reference(_robot(robot_name), cart)
    return cart, ref


def true_robot(s: Scenario):
    robot = _robot(s.robot)
    changes = {}
    if s.payload_mass is not None:
        changes["payload_mass"] = s.payload_mass
    if s.plant_friction_scale != 1.0:
        changes["friction_scale"] = s.plant_friction_scale
    return robot.with_changes(**changes) if changes else robot


def nominal_robot(s: Scenario):
    """The controller's model: the robot file's arm with the preset's identification error."""
    return _nominal(s.robot, s.plant == "rigid", s.model_mass_scale)


@lru_cache(maxsize=16)
def _nominal(robot_name: str, exact: bool, model_mass_scale: float | None):
    robot = _robot(robot_name)
    if exact and model_mass_scale is None:
        return robot  # the ideal contrast: the model is exact
    err = dict(PAPER_MODEL_ERROR)
    if model_mass_scale is not None:
        err["mass_scale"] = err["inertia_scale"] = model_mass_scale
    return robot.with_changes(**err)


@lru_cache(maxsize=32)
def _feedforward_table(s_key: tuple, mode: str):
    """The u_ff table (Eq. 10-11) of a nominal model along a reference, shared by the runs of a
    worker that use the same model and path (the paper's precomputed "background program")."""
    from ..control import feedforward_current

    robot_name, exact, scale, w, cycles, dwell = s_key
    _, ref = circle_reference(robot_name, w, cycles, dwell)
    table = feedforward_current(_nominal(robot_name, exact, scale), ref, mode)
    table.flags.writeable = False
    return table


def make_controller(kind: str, nominal, ref, config_path: str | None = None, ff_key: tuple | None = None):
    """A controller of ``kind`` on the nominal model; gains from the defaults or ``config_path``.

    ``ff_key`` names the (model, reference) pair so the feedforward table can be reused.
    """
    from ..control import CascadeADRC, CascadePI, SecondOrderADRC, load_controller_config

    if kind not in CONTROLLERS:
        raise ConfigError(None, "controller", kind, f"one of {', '.join(CONTROLLERS)}")
    cls = {"adrc": CascadeADRC, "adrc-leso": CascadeADRC, "adrc2": SecondOrderADRC, "pi": CascadePI,
           "pi+ff": CascadePI}[kind]
    base = {"pi+ff": "pi", "adrc-leso": "adrc"}.get(kind, kind)
    cfg = load_controller_config(config_path, base, tick=TICK, n=nominal.n)
    if kind == "pi+ff":
        cfg = dataclasses.replace(cfg, feedforward="full", velocity_feedforward=True)
    elif kind == "adrc-leso":
        cfg = dataclasses.replace(cfg, eso="linear_exact")
    u_ff = _feedforward_table(ff_key, cfg.feedforward) if ff_key is not None else None
    return cls(cfg, nominal, ref, u_ff=u_ff)


def run_scenario(s: Scenario, progress=None) -> Run:
    """Build and simulate one scenario, then measure it."""
    cart, ref = circle_reference(s.robot, float(s.w), int(s.cycles), float(s.dwell))
    robot = true_robot(s)
    load = None
    if s.disturbance is not None:
        load = loads.pulse(s.disturbance.t0, s.disturbance.width, np.array(s.disturbance.torque), n=robot.n)
    plant = Plant(robot, plant_config(s.plant, s.seed), tau_load=load)
    nominal = nominal_robot(s)
    ff_key = (s.robot, s.plant == "rigid", s.model_mass_scale, float(s.w), int(s.cycles), float(s.dwell))
    ctrl = make_controller(s.controller, nominal, ref, s.controller_config, ff_key=ff_key)
    res = simulate(plant, ctrl, ref, options=SimOptions(dt=TICK, record_every=s.record_every),
                   progress=progress,
                   config={"scenario": dataclasses.asdict(s), "controller": _config_dict(ctrl)})
    res.meta["experiment"] = s.key()
    run = Run(scenario=s, result=res)
    run.metrics = measure(run, cart, ref)
    return run


def _config_dict(ctrl) -> dict:
    cfg = getattr(ctrl, "config", None)
    if cfg is None or not dataclasses.is_dataclass(cfg):
        return {}
    out = {}
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        out[f.name] = v.tolist() if isinstance(v, np.ndarray) else v
    out["kind"] = type(ctrl).__name__
    return out


# ---------------------------------------------------------------------- metrics
def measure(run: Run, cart, ref) -> dict:
    """Joint, Cartesian (encoders through FK, as the paper), contour and true-link errors."""
    s, res = run.scenario, run.result
    robot = _robot(s.robot)
    eta = robot.drives.eta
    rec = s.record_every
    idx = np.arange(len(res.time)) * rec
    q_meas = res["y_motor"] / eta
    q_ref = ref.q[np.minimum(idx, len(ref) - 1)]
    je = M.joint_error(q_meas, q_ref)
    x_ref = ref.x[np.minimum(idx, len(ref) - 1)]
    x_meas = M.tool_points(robot, q_meas)     # as the paper: encoders through FK
    x_link = M.tool_points(robot, res["q"])   # the true tool point (gear deflection included)
    ce = M.cartesian_error_points(x_meas, x_ref)
    le = M.cartesian_error_points(x_link, x_ref)
    circle = Circle.through(PAPER_A, PAPER_B, PAPER_C)
    co = M.contour_error(x_meas, circle)
    tr = M.startup_transient(res.time, ce.error * 1e3, cart.first_ramp_end, band=0.01,
                             t_start=cart.move_times[0, 0])
    m = {
        "experiment": "circle", "plant": s.plant, "controller": s.controller, "w": float(s.w),
        "joint_max_error_rad": je.max_abs.tolist(), "joint_rms_error_rad": je.rms.tolist(),
        "cartesian_max_error_mm": ce.max_mm, "cartesian_rms_error_mm": ce.rms_mm,
        "contour_max_error_mm": co.max_mm, "contour_rms_error_mm": co.rms_mm,
        "link_cartesian_max_error_mm": le.max_mm, "link_cartesian_rms_error_mm": le.rms_mm,
        "startup_max_error_mm": tr.max_during_ramp,
        "settling_time_10um_s": tr.settling_time if math.isfinite(tr.settling_time) else None,
        "peak_current_A": np.abs(res["i"]).max(axis=0).tolist(),
        "real_time_factor": res.meta.get("real_time_factor"),
    }
    if s.cycles > 1:
        stops = np.minimum(cart.stop_indices // rec, len(res.time) - 1)
        pts_mm = x_meas[stops] * 1e3
        rep = M.repeatability(pts_mm, PAPER_A * 1e3)  # in mm, as Table 3
        m["stop_points_mm"] = pts_mm.tolist()
        m["repeatability"] = _as_dict(rep)
    run.result.signals["x_meas"] = x_meas
    run.result.signals["x_ref"] = x_ref
    return m


def _as_dict(obj) -> dict:
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = v.tolist() if isinstance(v, np.ndarray) else (float(v) if isinstance(v, (np.floating,)) else v)
    return out
