"""Why did a simulation diverge? Name the gain or limit that most likely made the loop unstable.

:func:`likely_cause` is called where a run stops with :class:`~adrcarm.errors.SimulationDiverged`
(joint, time, reason) and adds what the joint, time and reason alone do not say: which rule of
docs/controllers.md the loop of that joint breaks, on the plant it actually drives, and what the
recorded signals show (a saturated current, an observer state that blew up first, a growing
oscillation at a loop's Nyquist rate).

Two kinds of evidence, both for the diverged joint:

* **rules** on the configuration and the plant: the Euler limits of the observers
  (spectral radius of ``I + h A``), the sampled P laws ``h k < 2`` with the plant's *true* gain
  ``b / b0`` (``b = k_m / (J_m + M_jj(q) / eta^2)`` at the posture where it diverged), the cascade
  rule ``h (beta_obs + k) < 2``, observer bandwidths above the Nyquist rate, and the sampled
  velocity loop through the first-order current loop and the sensor/command delays, whose poles
  are computed with python-control (``c2d`` of the current loop and motor, closed by the P law);
* **signals**: the current command pinned at its limit for the last ticks (and whether the
  feedforward alone already asks for more), the first controller probe to become non-finite or
  huge, and the frequency of the current's oscillation before the end.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.base import nominal_b0
from ..control.primitives import linear_zone_gain
from ..control.rules import pd_gains, sampled_pd_matrix
from ..tick import TICK

__all__ = ["diagnose", "likely_cause", "loop_findings", "signal_findings", "velocity_loop_radius",
           "SATURATED_TICKS"]

#: The current command counts as "saturated" when it sat at its limit for at least this many
#: ticks before the end (10 ms at the 200 us tick: longer than any transient of the 200 us loop).
SATURATED_TICKS = 50

_OBSERVER_OF = {
    "z11": "ESO1 (position loop: beta01, beta02 at h1)",
    "z12": "ESO1 (position loop: beta01, beta02 at h1)",
    "z21": "ESO2 (velocity loop: beta03, beta04 at h2)",
    "z22": "ESO2 (velocity loop: beta03, beta04 at h2)",
    "z1": "the ESO (beta01..beta03 at h)", "z2": "the ESO (beta01..beta03 at h)",
    "z3": "the ESO (beta01..beta03 at h)",
    "x1": "the feedback TD (td_r, h0)", "x2": "the feedback TD (td_r, h0)",
    "e0": "the position-loop integrator (beta0)", "e2": "the velocity-loop integrator (beta2)",
    "u1": "the velocity command u1", "u": "the current command u",
}


def _kind(cfg) -> str | None:
    """The gains table of ``cfg`` (``adrc``, ``pi``, ``adrc2``), or None."""
    from ..control.kinds import kind_of_config

    return kind_of_config(cfg)


def _euler_radius(h, betas, alphas, deltas, j) -> float:
    from ..control.eso import euler_error_matrix

    M = euler_error_matrix(h, betas, alphas, deltas)[j]
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def velocity_loop_radius(b: float, k_over_b0: float, omega_c: float | None, h: float,
                         delay: float = 0, eso: tuple[float, float] | None = None,
                         b0: float | None = None) -> float:
    """Spectral radius of a sampled velocity loop through a current loop and a delay.

    Motor: ``v' = b i`` [motor rad/s^2 per A]; current loop ``i' = omega_c (u - i)`` (``None``:
    ideal, ``i = u``); the command ``u`` is applied ``delay`` samples late (any real >= 0) and held (ZOH): the
    plant :func:`adrcarm.analysis.models.velocity_plant`, discretised exactly.

    Without ``eso`` the law is ``u = -k_over_b0 v``. With ``eso = (beta03, k04)`` it is the
    cascade ADRC's velocity loop (Eq. 20 in the fal linear zone, slope ``k04`` of the z22
    channel): ``u_i = -k z21 - z22``, ``u = u_i / b0`` and the Euler ESO2
    ``z21+ = z21 + h (z22 - beta03 (z21 - v) + u_i)``, ``z22+ = z22 - h k04 (z21 - v)``
    (``k = k_over_b0 * b0``; ``b0`` required).
    """
    from .models import velocity_plant   # python-control and scipy, only when a run diverged

    Ad, Bd, C = velocity_plant(b, omega_c, h, delay)
    nx = Ad.shape[0]                                     # plant and stored commands
    ne = 0 if eso is None else 2
    N = nx + ne
    M = np.zeros((N, N))
    M[:nx, :nx] = Ad
    # the command of this sample as a row over the state: u = F x
    F = np.zeros(N)
    if eso is None:
        F[:nx] = -k_over_b0 * C[0]
    else:
        if b0 is None:
            raise ValueError("b0 is needed with eso")
        beta03, k04 = eso
        k = k_over_b0 * b0
        iz1, iz2 = nx, nx + 1
        F[iz1], F[iz2] = -k / b0, -1.0 / b0
        # z21+ = (1 - h beta03 - h k) z21 + h beta03 v   (the z22 terms cancel)
        M[iz1, iz1] = 1.0 - h * beta03 - h * k
        M[iz1, :nx] = h * beta03 * C[0]
        # z22+ = z22 - h k04 (z21 - v)
        M[iz2, iz2] = 1.0
        M[iz2, iz1] = -h * k04
        M[iz2, :nx] = h * k04 * C[0]
    M[:nx, :] += Bd @ F[None, :]      # the command drives the plant or enters the delay line
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def _true_gain(robot, nominal, cfg, j, q, elastic=False) -> tuple[float, float]:
    """``(b, b0)`` of joint ``j`` [motor rad/s^2 per A]: the plant's true gain and the
    controller's nominal ``b0 = zeta k_m / J`` (Eq. 13, :func:`~adrcarm.control.nominal_b0`).

    Rigid joint: ``b = k_m / (J_m + M_jj(q) / eta^2)`` at posture ``q``. Elastic joint: at the
    velocity loop's frequencies (far above the gear resonance) the link does not follow the
    rotor, so the motor sees its own inertia: ``b = k_m / (J_m + J_extra)`` (``J_extra``: what the
    motor drives besides its rotor, part of the true gain and never of ``b0``)."""
    d = robot.drives
    eta = float(d.eta[j])
    if elastic:
        b = float(d.k_m[j]) / (float(d.J_m[j]) + float(d.J_extra[j]))
    else:
        M = robot.mass_matrix(np.asarray(q, float))      # with armature, joint side
        b = float(d.k_m[j]) * eta * eta / float(M[j, j])  # = k_m / (J_m + M_link_jj / eta^2)
    nom = nominal if nominal is not None else robot
    b0 = nominal_b0(nom, cfg.zeta, getattr(cfg, "b0_inertia", "rotor"))
    return b, float(b0[j])


def loop_findings(cfg, robot, plant_config: dict | None, joint: int, q=None,
                  nominal=None) -> list[tuple[float, str]]:
    """Rules of docs/controllers.md that joint ``joint`` breaks on this plant.

    Returns ``(severity, text)`` pairs; severity is the factor by which the rule is exceeded
    (a spectral radius, ``h k / 2``), so the largest is the likeliest cause.
    """
    kind = _kind(cfg)
    if kind is None:
        return []
    j = int(joint)
    pc = plant_config or {}
    out: list[tuple[float, str]] = []
    q = robot.q_home if q is None else q
    b, b0 = _true_gain(robot, nominal, cfg, j, q, bool(pc.get("elastic", False)))
    g = b / b0
    J = j + 1

    def add(sev, text):
        if sev >= 1.0:
            out.append((float(sev), text))

    omega_c = None
    if pc.get("current_loop", True):
        bw = pc.get("current_bandwidth")
        omega_c = float(bw[j]) if bw is not None else float(robot.drives.current_bandwidth[j])
    delay = float(pc.get("delay_ticks", 0) or 0) + float(pc.get("command_delay_ticks", 0) or 0)
    delay = int(delay) if delay.is_integer() else delay   # command delays are real (tau_c / tick)

    if kind in ("adrc", "pi"):
        h1, h2 = cfg.h1, cfg.h2
        if kind == "adrc":
            a = np.asarray(cfg.law_alpha, float) if cfg.law == "nonlinear" else np.ones(cfg.n)
            k1 = float(linear_zone_gain(cfg.beta1, a, cfg.law_delta)[j])
            kv = float(linear_zone_gain(cfg.beta2, a, cfg.law_delta)[j])
            kv_name = "beta2"
        else:
            k1 = float(linear_zone_gain(cfg.beta1, cfg.prop_alpha, cfg.fal_delta)[j])
            kv = float(linear_zone_gain(cfg.beta3, cfg.prop_alpha, cfg.fal_delta)[j])
            kv_name = "beta3"
        add(h2 * kv * g / 2.0,
            f"the velocity loop's sampled P law is beyond the Euler limit: h2 {kv_name} b/b0 = "
            f"{h2:g} x {kv:g} x {g:.3g} = {h2 * kv * g:.3g} >= 2 (b/b0 = {g:.3g}: the plant's true "
            f"gain against the nominal b0 at the posture reached); lower {kind}.{kv_name} below "
            f"{2.0 / (h2 * g):.4g}")
        add(h1 * k1 / 2.0,
            f"the position loop's sampled P law is beyond the Euler limit: h1 beta1 = "
            f"{h1 * k1:.3g} >= 2; lower {kind}.beta1 below {2.0 / h1:.4g}")
        eso = None
        if kind == "adrc" and cfg.eso == "nonlinear":
            k04 = float(linear_zone_gain(cfg.beta04, cfg.eso2_alpha, cfg.eso2_delta)[j])
            eso = (float(cfg.beta03[j]), k04)
        elif kind == "adrc" and cfg.eso == "linear_euler":
            w = float(cfg.omega_o2[j])
            eso = (2 * w, w * w)
        d2 = delay * cfg.tick / h2 if delay else 0   # the delay in velocity samples, exact
        d2 = round(d2) if abs(d2 - round(d2)) < 1e-9 else d2
        rho_v = velocity_loop_radius(b, kv / b0, omega_c, h2, d2, eso, b0)
        velocity_loop = (rho_v,
                         f"the sampled velocity loop{' with ESO2' if eso else ''} through the "
                         f"current loop ({'ideal' if omega_c is None else f'{omega_c:.4g} rad/s'})"
                         f" and {delay} tick(s) of delay has a pole at |z| = {rho_v:.3f} >= 1 "
                         f"({kind}.{kv_name} = {kv:g}, b/b0 = {g:.3g}); lower {kind}.{kv_name} "
                         "or the delays")
        if kind == "adrc":
            if cfg.eso == "nonlinear":
                r1 = _euler_radius(h1, [cfg.beta01, cfg.beta02], [1.0, cfg.eso1_alpha],
                                   [1.0, cfg.eso1_delta], j)
                r2 = _euler_radius(h2, [cfg.beta03, cfg.beta04], [1.0, cfg.eso2_alpha],
                                   [1.0, cfg.eso2_delta], j)
                add(r1, f"ESO1 is beyond its Euler limit at h1 = {h1:g} s: spectral radius of "
                        f"I + h A = {r1:.3g} >= 1 (h1 beta01 = {h1 * cfg.beta01[j]:.3g}); lower "
                        "adrc.beta01/beta02")
                add(r2, f"ESO2 is beyond its Euler limit at h2 = {h2:g} s: spectral radius of "
                        f"I + h A = {r2:.3g} >= 1 (h2 beta03 = {h2 * cfg.beta03[j]:.3g}); lower "
                        "adrc.beta03/beta04")
                bo1, bo2, n1, n2 = cfg.beta01[j], cfg.beta03[j], "beta01", "beta03"
            elif cfg.eso == "linear_euler":
                from ..control.eso import bandwidth_gains

                for w, h, key, nm in ((cfg.omega_o1[j], h1, "omega_o1", "ESO1"),
                                      (cfg.omega_o2[j], h2, "omega_o2", "ESO2")):
                    r = _euler_radius(h, bandwidth_gains(np.array([w]), 1), None, None, 0)
                    add(r, f"{nm} (linear Euler, bandwidth {w:g} rad/s) is beyond its Euler "
                           f"limit at h = {h:g} s: spectral radius {r:.3g} >= 1 (omega h = "
                           f"{w * h:.3g}, the limit is 2); lower adrc.{key}")
                bo1, bo2, n1, n2 = 2 * cfg.omega_o1[j], 2 * cfg.omega_o2[j], "2 omega_o1", \
                    "2 omega_o2"
            else:
                for w, h, key, nm in ((cfg.omega_o1[j], h1, "omega_o1", "ESO1"),
                                      (cfg.omega_o2[j], h2, "omega_o2", "ESO2")):
                    add(w * h / math.pi,
                        f"{nm}'s bandwidth {w:g} rad/s is above the sampling limit pi / h = "
                        f"{math.pi / h:.4g} rad/s at h = {h:g} s; lower adrc.{key}")
                bo1 = bo2 = None
            if bo1 is not None:
                add(h1 * (bo1 + k1) / 2.0,
                    f"the position law feeds z11 back into the Euler ESO1: pole 1 - h1 ({n1} + "
                    f"beta1) = {1 - h1 * (bo1 + k1):.3g} <= -1; lower adrc.beta1 or {n1}")
                add(h2 * (bo2 + kv) / 2.0,
                    f"the velocity law feeds z21 back into the Euler ESO2: pole 1 - h2 ({n2} + "
                    f"beta2) = {1 - h2 * (bo2 + kv):.3g} <= -1; lower adrc.beta2 or {n2}")
    else:  # adrc2
        h = cfg.h
        kp, kd = (float(k[j]) * g for k in pd_gains(cfg))
        r = float(np.max(np.abs(np.linalg.eigvals(sampled_pd_matrix(h, kp, kd)))))
        add(r, f"the PD law on the sampled double integrator with the true gain b/b0 = {g:.3g} has "
               f"spectral radius {r:.3g} >= 1 at h = {h:g} s; lower adrc2.kp/kd")
        if cfg.eso == "nonlinear":
            r = _euler_radius(h, [cfg.beta01, cfg.beta02, cfg.beta03],
                              [1.0, cfg.eso_alpha2, cfg.eso_alpha3],
                              [1.0, cfg.eso_delta, cfg.eso_delta], j)
            add(r, f"the ESO is beyond its Euler limit at h = {h:g} s: spectral radius {r:.3g} "
                   ">= 1; lower adrc2.beta01..beta03")
        elif cfg.eso == "linear_exact":
            w = float(cfg.omega_o[j])
            add(w * h / math.pi, f"the ESO bandwidth {w:g} rad/s is above the sampling limit "
                                 f"pi / h = {math.pi / h:.4g} rad/s; lower adrc2.omega_o")
    if kind in ("adrc", "pi") and not out:
        # the whole velocity loop, when no single rule above explains it (delays, current loop)
        add(*velocity_loop)
    zeta = float(np.asarray(cfg.zeta, float)[j])
    if zeta > 10.0:
        add(zeta / 10.0, f"zeta = {zeta:g} makes b0 = zeta k_m / J so large that the feedback "
                         f"current u_i / b0 is a {zeta:g}th of what the gains ask: the loop is "
                         "effectively open (Table 2: 0.95-0.99)")
    out.sort(key=lambda x: -x[0])
    return out


def _trailing(mask) -> int:
    """Number of True values at the end of a boolean array."""
    if mask.size == 0 or not mask[-1]:
        return 0
    idx = np.flatnonzero(~mask)
    return int(mask.size - (idx[-1] + 1)) if idx.size else int(mask.size)


def signal_findings(cfg, robot, plant_config: dict | None, joint: int, signals: dict | None,
                    dt: float | None = None) -> list[str]:
    """What the recorded signals of joint ``joint`` show before the end of the run."""
    if not signals:
        return []
    j = int(joint)
    out = []
    dt = float(dt if dt is not None else getattr(cfg, "tick", TICK))
    # the first controller state to blow up
    first, who = None, None
    for name, arr in signals.items():
        if not name.startswith("ctrl."):
            continue
        a = np.asarray(arr, float)
        if a.ndim != 2 or a.shape[1] <= j or a.shape[0] == 0:
            continue
        bad = ~np.isfinite(a[:, j]) | (np.abs(np.nan_to_num(a[:, j], nan=0.0)) > 1e12)
        if bad.any():
            k = int(np.argmax(bad))
            if first is None or k < first:
                first, who = k, name[5:]
    if who is not None:
        obs = _OBSERVER_OF.get(who, who)
        out.append(f"ctrl.{who} was the first controller signal to become non-finite or huge "
                   f"(sample {first}): {obs} diverged first")
    i_cmd = signals.get("i_cmd")
    if i_cmd is not None:
        i = np.asarray(i_cmd, float)
        if i.ndim == 2 and i.shape[0] > 0 and i.shape[1] > j:
            ij = i[:, j]
            lim = None
            if cfg is not None and hasattr(cfg, "current_limit_scale"):
                lim = float(cfg.current_limit_scale) * float(robot.drives.i_peak[j])
            pk = (plant_config or {}).get("i_peak")
            if pk is not None:
                lim = min(lim, float(pk[j])) if lim is not None else float(pk[j])
            if lim is not None and np.isfinite(ij).any():
                sat = np.abs(np.nan_to_num(ij, nan=0.0)) >= lim * (1 - 1e-6)
                n_sat = _trailing(sat)
                if n_sat >= SATURATED_TICKS:
                    tail = ij[-n_sat:]
                    flips = int(np.sum(np.sign(tail[1:]) != np.sign(tail[:-1])))
                    if flips > n_sat // 4:
                        f = flips / (2.0 * n_sat * dt)
                        out.append(f"the current command jumped between +-{lim:.4g} A (the limit) "
                                   f"for the last {n_sat} ticks ({n_sat * dt * 1e3:.4g} ms), "
                                   f"about {f:.4g} Hz: an unstable sampled loop held only by the "
                                   "current limit")
                    else:
                        txt = (f"the current command was saturated at {np.sign(tail[-1]) * lim:+.4g} "
                               f"A (the limit) for the last {n_sat} ticks "
                               f"({n_sat * dt * 1e3:.4g} ms)")
                        uff = signals.get("ctrl.u_ff")
                        if uff is not None and np.asarray(uff).shape[0] >= n_sat:
                            need = float(np.max(np.abs(np.asarray(uff, float)[-n_sat:, j])))
                            if need >= lim:
                                txt += (f"; the feedforward alone asks {need:.4g} A: the drive "
                                        "cannot deliver the torque of this reference and load")
                        else:
                            txt += ": the drive cannot deliver the torque the loop asks for"
                        out.append(txt)
            elif lim is None:
                pass
    return out


def likely_cause(controller_config, robot, plant_resolved_config, joint, signals,
                 *, nominal=None, dt: float | None = None) -> str | None:
    """The gain or limit that most likely made joint ``joint``'s loop diverge, or None.

    Parameters
    ----------
    controller_config : ADRCConfig, ADRC2Config, PIConfig or None
        The configuration the controller ran with.
    robot : Robot
        The plant's (true) robot.
    plant_resolved_config : dict or None
        ``Plant.resolved_config()`` (current bandwidth, delays, i_peak).
    joint : int
        The diverged joint, 0-based (``SimulationDiverged.joint``).
    signals : dict or None
        Recorded signals up to the divergence, ``name -> (N, n)`` (``i_cmd``, ``q``,
        ``ctrl.*`` ...); may be empty.
    nominal : Robot, optional
        The controller's nominal robot (default: ``robot``), for ``b0``.
    dt : float, optional
        Tick of the recorded signals [s] (default ``controller_config.tick``).

    Returns
    -------
    str or None
        One sentence ``"likely cause: ...; evidence: ..."``, or None when no rule is broken and
        the signals show nothing particular.
    """
    try:
        j = int(joint)
    except (TypeError, ValueError):
        return None
    if robot is None or not 0 <= j < getattr(robot, "n", 0):
        return None
    q = None
    if signals and "q" in signals:
        qs = np.asarray(signals["q"], float)
        if qs.ndim == 2 and qs.shape[0] and qs.shape[1] == robot.n:
            finite = np.all(np.isfinite(qs), axis=1)
            if finite.any():
                q = qs[np.flatnonzero(finite)[-1]]
    rules = []
    if controller_config is not None:
        try:
            rules = loop_findings(controller_config, robot, plant_resolved_config, j, q, nominal)
        except Exception:  # a diagnosis must never hide the divergence it explains
            rules = []
    try:
        evidence = signal_findings(controller_config, robot, plant_resolved_config, j, signals, dt)
    except Exception:
        evidence = []
    if not rules and not evidence:
        return None
    parts = []
    if rules:
        parts.append("likely cause: " + rules[0][1])
        if len(rules) > 1:
            parts.append("also: " + "; ".join(t for _, t in rules[1:3]))
    if evidence:
        parts.append(("evidence: " if rules else "likely cause: ") + "; ".join(evidence))
    return f"joint {j + 1}: " + ". ".join(parts)


def diagnose(plant, controller, joint, signals, dt) -> str | None:
    """:func:`likely_cause` of a simulated run that diverged at ``joint``, from the plant (its
    true ``robot`` and ``resolved_config()``), the controller (its ``config`` and nominal
    ``robot``) and the ``signals`` recorded every ``dt`` s: what ``simulate(...,
    diagnose=diagnose)`` appends to a :class:`~adrcarm.errors.SimulationDiverged`."""
    return likely_cause(getattr(controller, "config", None), getattr(plant, "robot", None),
                        plant.resolved_config(), joint, signals,
                        nominal=getattr(controller, "robot", None), dt=dt)
