"""Is a run's loop stable? The linear check at its start pose and a hold test, per joint.

:func:`loop_stability` answers it for a resolved run (its true arm, its nominal model, its plant
and its controller), before its errors are reported as results:

- **linear**: the spectral radius ``rho`` of the whole sampled closed loop of every joint at the
  run's start pose, with its phase and gain margins at the current command
  (:func:`adrcarm.analysis.analyze.loop_check`, the stability part of ``analyze_joint``, on :func:`adrcarm.analysis.models.joint_plant`
  with the plant's options, :func:`adrcarm.scenario.run.plant_options`); ``rho >= 1`` is a loop
  that is linearly unstable there;
- **hold**: the arm held still at the start pose with the run's plant (its noise, quantisation,
  friction and delay, no load) and controller on the compiled engine: after :data:`HOLD_SETTLE_S`
  the peak-to-peak of each joint's current command over :data:`HOLD_MEASURE_S` (the command, not
  the measured current: the plant's current noise is not in it, so a loop at rest reads 0),
  limited to :data:`RIPPLE_LIMIT` of the rated current (the drives' ``i_rated``). The hold is run
  twice: with the plant's sensor noise, and without it (encoder and current noise off, everything
  else the same). A ripple above the limit **without the noise** is a limit cycle, an oscillation
  the loop sustains by itself (a loop that is linearly unstable and held in bounds by the current
  limit or friction, one that hunts between encoder counts, or an observer's integral action
  against Coulomb friction). A ripple above the limit only with the noise is the noise driven
  through the loop's gains (*noise ripple*): reported, not a limit cycle.

A loop is *flagged* when it is linearly unstable or limit-cycling on any joint
(docs/experiments.md, "Stability").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .spec import ControllerSpec, NominalSpec, PlantSpec, RobotRef, RunSpec

#: the hold test: seconds to settle, then seconds over which the current's peak-to-peak is measured
HOLD_SETTLE_S = 0.3
HOLD_MEASURE_S = 0.2
#: a hold ripple above this share of the rated current flags the loop
RIPPLE_LIMIT = 0.05
#: the frequency points of the margins (enough for PM and GM; the Bode plots of analyze use more)
_N_FREQ = 200


@dataclass(frozen=True)
class JointStability:
    """One joint: ``rho`` of the sampled closed loop, PM [deg] and GM [dB] at the current command
    (None where the loop does not cross), the hold test's current-command peak-to-peak [A] with the
    plant's sensor noise and without it, and its limit (:data:`RIPPLE_LIMIT` x rated) [A]."""

    joint: int
    rho: float
    phase_margin_deg: float | None
    gain_margin_db: float | None
    hold_ripple_A: float
    ripple_limit_A: float
    hold_ripple_quiet_A: float = 0.0      # the same hold with the encoder and current noise off

    @property
    def unstable(self) -> bool:
        return not self.rho < 1.0

    @property
    def limit_cycling(self) -> bool:
        """Ripples above the limit without sensor noise: an oscillation the loop sustains itself."""
        return not self.hold_ripple_quiet_A <= self.ripple_limit_A

    @property
    def noise_ripple(self) -> bool:
        """Ripples above the limit only with the sensor noise: the noise through the loop's gains."""
        return not self.limit_cycling and not self.hold_ripple_A <= self.ripple_limit_A

    def to_json(self) -> dict:
        return {"joint": self.joint, "spectral_radius": _num(self.rho), "phase_margin_deg": _num(self.phase_margin_deg),
                "gain_margin_db": _num(self.gain_margin_db), "hold_ripple_A": _num(self.hold_ripple_A),
                "hold_ripple_quiet_A": _num(self.hold_ripple_quiet_A),
                "ripple_limit_A": _num(self.ripple_limit_A), "linearly_unstable": self.unstable,
                "limit_cycling": self.limit_cycling, "noise_ripple": self.noise_ripple}


@dataclass(frozen=True)
class LoopStability:
    """A controller on a plant: the pose checked [rad] and each joint's :class:`JointStability`."""

    controller: str
    kind: str
    pose_rad: tuple[float, ...]
    joints: tuple[JointStability, ...]

    @property
    def unstable_joints(self) -> tuple[int, ...]:
        return tuple(j.joint for j in self.joints if j.unstable)

    @property
    def limit_cycling_joints(self) -> tuple[int, ...]:
        return tuple(j.joint for j in self.joints if j.limit_cycling)

    @property
    def noise_ripple_joints(self) -> tuple[int, ...]:
        return tuple(j.joint for j in self.joints if j.noise_ripple)

    @property
    def flagged(self) -> bool:
        return bool(self.unstable_joints or self.limit_cycling_joints)

    def problem(self) -> str | None:
        """What is wrong, in words ("linearly unstable on joints 1-6 (rho up to 1.94); limit-cycling
        ..."), or None for a loop that passed."""
        parts = []
        if self.unstable_joints:
            rho = max(j.rho for j in self.joints if j.unstable)
            shown = f"{rho:.2f}" if rho >= 1.005 else f"{rho:.4f}"    # 1.0003 is not "1.00"
            parts.append(f"linearly unstable on {joint_list(self.unstable_joints)} (rho up to {shown})")
        if self.limit_cycling_joints:
            worst = max(self.joints, key=lambda j: j.hold_ripple_quiet_A / j.ripple_limit_A)
            parts.append(f"limit-cycling at rest on {joint_list(self.limit_cycling_joints)} (current "
                         f"ripple without sensor noise up to {worst.hold_ripple_quiet_A:.2g} A peak-to-peak on "
                         f"joint {worst.joint}, limit {worst.ripple_limit_A:.2g} A)")
        return " and ".join(parts) or None

    def noise_note(self) -> str | None:
        """The joints whose current ripples at rest above the limit only with the sensor noise, in
        words, or None."""
        js = self.noise_ripple_joints
        if not js:
            return None
        worst = max((j for j in self.joints if j.noise_ripple), key=lambda j: j.hold_ripple_A / j.ripple_limit_A)
        return (f"ripples at rest by its sensor noise on {joint_list(js)} (up to {worst.hold_ripple_A:.2g} A "
                f"peak-to-peak on joint {worst.joint}, limit {worst.ripple_limit_A:.2g} A; within the limit "
                f"without the noise)")

    def to_json(self) -> dict:
        return {"controller": self.controller, "kind": self.kind, "pose_rad": list(self.pose_rad),
                "flagged": self.flagged, "problem": self.problem(), "noise_ripple": self.noise_note(),
                "joints": [j.to_json() for j in self.joints]}


def joint_list(joints) -> str:
    """``(1, 2, 3, 5)`` as ``"joints 1-3, 5"``, ``(3,)`` as ``"joint 3"``."""
    js = sorted(joints)
    out, i = [], 0
    while i < len(js):
        k = i
        while k + 1 < len(js) and js[k + 1] == js[k] + 1:
            k += 1
        out.append(f"{js[i]}" if k == i else f"{js[i]}-{js[k]}")
        i = k + 1
    return ("joint " if len(js) == 1 else "joints ") + ", ".join(out)


def warning_line(checked) -> str | None:
    """One line naming every flagged loop of ``checked`` (``(label, LoopStability)`` pairs), or
    None when none is flagged: the first line of a summary and the command line's warning."""
    bad = [f"{label} is {st.problem()}" for label, st in checked if st.flagged]
    if not bad:
        return None
    return ("WARNING: " + "; ".join(bad) + ". The numbers of a flagged loop are not results of a stable "
            "loop (see Stability).")


def markdown_table(checked) -> list[str]:
    """The stability table of ``checked`` (``(label, LoopStability)`` pairs): per loop and joint
    rho, PM, GM and the hold ripple against its limit."""
    out = [f"Per joint at the start pose: rho = spectral radius of the sampled closed loop (>= 1: linearly "
           f"unstable); PM / GM of the loop at the current command; hold = peak-to-peak of the current "
           f"command while the arm holds still ({HOLD_SETTLE_S:g} s to settle, then {HOLD_MEASURE_S:g} s), "
           f"with the plant's sensor noise and without it; above {RIPPLE_LIMIT:.0%} of the rated current "
           f"(i_peak / 3) without the noise is a LIMIT CYCLE, only with it NOISE RIPPLE (not flagged). "
           f"docs/experiments.md.", "",
           "| loop | joint | rho | PM [deg] | GM [dB] | hold ripple [A] | without noise [A] | limit [A] | verdict |",
           "|---|---|---|---|---|---|---|---|---|"]
    for label, st in checked:
        for j in st.joints:
            verdict = ", ".join(w for w, bad in (("UNSTABLE", j.unstable), ("LIMIT CYCLE", j.limit_cycling),
                                                 ("noise ripple", j.noise_ripple)) if bad)
            out.append(f"| {label} | {j.joint} | {j.rho:.3f} | {_cell(j.phase_margin_deg)} | {_cell(j.gain_margin_db)} | "
                       f"{j.hold_ripple_A:.3g} | {j.hold_ripple_quiet_A:.3g} | {j.ripple_limit_A:.3g} | {verdict or 'ok'} |")
    return out


def _cell(x) -> str:
    return "-" if x is None else f"{x:.1f}"


def loop_stability(spec: RunSpec) -> LoopStability:
    """The stability of ``spec``'s loop at its start pose (module doc). Cached per process by what
    it depends on: the robot, the plant (without its loads), the nominal model, the controller and
    the start pose, so the runs of a reproduction that differ only in speed share one check."""
    from .run import trajectory

    _, ref, _ = trajectory(spec)
    q0 = tuple(float(x) for x in ref.q[0])
    plant = _unloaded(spec.plant)
    return _loop_stability(spec.robot, plant, spec.nominal, spec.controller, spec.source, spec.tick, spec.seed, q0)


def _unloaded(plant: PlantSpec) -> PlantSpec:
    import dataclasses

    return dataclasses.replace(plant, loads=())


def joint_channels(robot_ref: RobotRef, plant: PlantSpec, nominal: NominalSpec, controller: ControllerSpec,
                   source: str, tick: float, q=None):
    """What a loop's linear check is made of: ``(true arm, controller's model, kind, configuration,
    pose, [(b0, channel)] per joint)``, each joint's channel
    (:func:`~adrcarm.analysis.models.joint_plant`) from the true arm with the plant's options
    (:func:`~adrcarm.scenario.run.plant_options`) at the pose ``q`` (None: the robot's home pose,
    point A for the JR605), ``b0`` from the controller's model."""
    from ..analysis.models import b0_of, joint_plant
    from ..control import kinds
    from .run import _true_robot, nominal_robot, plant_options

    true = _true_robot(robot_ref, plant)
    nominal_arm = nominal_robot(robot_ref, nominal)
    kind = kinds.get(controller.kind)
    cfg = kind.load_config(source, tick=tick, n=true.n, table=controller.gains_dict())
    q = np.asarray(true.q_home if q is None else q, float)
    b0 = b0_of(cfg, nominal_arm)
    opts = plant_options(plant)
    channels = [(float(b0[j]), joint_plant(true, j, q, h=tick, **opts)) for j in range(true.n)]
    return true, nominal_arm, kind, cfg, q, channels


@lru_cache(maxsize=64)
def _loop_stability(robot_ref: RobotRef, plant: PlantSpec, nominal: NominalSpec, controller: ControllerSpec,
                    source: str, tick: float, seed: int, q0: tuple) -> LoopStability:
    from ..analysis.analyze import loop_check

    true, nominal_arm, kind, cfg, q, channels = joint_channels(robot_ref, plant, nominal, controller, source,
                                                               tick, q0)
    linear = []
    for b0, channel in channels:
        r = loop_check(controller.kind, cfg, b0, channel, n_freq=_N_FREQ)
        linear.append((r["spectral_radius"], r["phase_margin_deg"], r["gain_margin_db"]))
    ripple = hold_ripple(true, nominal_arm, plant, kind, cfg, q, tick, seed)
    quiet = quiet_plant(plant)
    ripple_quiet = ripple if quiet == plant else hold_ripple(true, nominal_arm, quiet, kind, cfg, q, tick, seed)
    limit = RIPPLE_LIMIT * np.asarray(true.drives.i_rated, float)
    joints = tuple(JointStability(j + 1, float(rho), _num(pm), _num(gm), hold_ripple_A=float(ripple[j]),
                                  ripple_limit_A=float(limit[j]), hold_ripple_quiet_A=float(ripple_quiet[j]))
                   for j, (rho, pm, gm) in enumerate(linear))
    return LoopStability(controller=controller.name, kind=controller.kind, pose_rad=q0, joints=joints)


def quiet_plant(plant: PlantSpec) -> PlantSpec:
    """``plant`` without its sensor noise (encoder and current noise 0; quantisation, friction and
    delay kept): the hold test's plant that tells a limit cycle from noise ripple."""
    import dataclasses

    return dataclasses.replace(plant, encoder_noise=0.0, current_noise=0.0)


def hold_ripple(true, nominal, plant: PlantSpec, kind, cfg, q, tick: float, seed: int) -> np.ndarray:
    """The hold test: each joint's current command's peak-to-peak [A] over the last
    :data:`HOLD_MEASURE_S` of :data:`HOLD_SETTLE_S` + :data:`HOLD_MEASURE_S` s of holding ``q``
    (the plant ``plant`` on the arm ``true``, the controller ``kind`` with ``cfg`` on ``nominal``).
    A run that diverges while holding still has an infinite ripple."""
    from ..control import feedforward_current
    from ..errors import SimulationDiverged
    from ..plant import Plant
    from ..sim import SimOptions, simulate
    from ..traj import JointReference
    from .run import plant_config

    duration = HOLD_SETTLE_S + HOLD_MEASURE_S
    ref = JointReference.hold(np.asarray(q, float), duration, tick)
    u_ff = None if cfg.feedforward == "off" else feedforward_current(nominal, ref, cfg.feedforward)
    ctrl = kind.build(cfg, nominal, ref, u_ff=u_ff)
    arm = Plant(true, plant_config(plant, true.n, seed))
    try:
        res = simulate(arm, ctrl, ref, duration=duration, options=SimOptions(dt=tick))
    except SimulationDiverged:
        return np.full(true.n, np.inf)
    return current_ripple(res.time, res["i_cmd"], HOLD_SETTLE_S - 1e-12)


def current_ripple(time, i_cmd, since: float) -> np.ndarray:
    """Each joint's current command's peak-to-peak [A] over the samples at ``time >= since``: the
    ripple of the hold test, and of the history matching's rest at the end of its circle."""
    i = np.asarray(i_cmd, float)[np.asarray(time, float) >= since]
    return i.max(axis=0) - i.min(axis=0)


def _num(x) -> float | None:
    """``x`` as a float, None where it is missing or not finite (no crossing, no margin)."""
    return None if x is None or not math.isfinite(x) else float(x)


__all__ = ["HOLD_MEASURE_S", "current_ripple", "HOLD_SETTLE_S", "JointStability", "LoopStability", "RIPPLE_LIMIT", "hold_ripple",
           "joint_channels", "joint_list", "loop_stability", "markdown_table", "quiet_plant", "warning_line"]
