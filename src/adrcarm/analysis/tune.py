"""``adrcarm tune``: per-joint bandwidths from margin targets, at the worst pose of a workspace sample.

For each joint the cascade ADRC (linear ESOs, exact discretisation, linear laws) gets four
bandwidths: the velocity loop's controller bandwidth ``beta2`` and observer bandwidth
``omega_o2 = r2 beta2``, the position loop's ``beta1`` and ``omega_o1 = r1 beta1``; the PI gets
``beta3`` and ``beta1`` by the same procedure (docs/controllers.md, "A fair tuning procedure").

1. **Poses.** A scrambled Sobol sample of the joint ranges (``scipy.stats.qmc``) plus ``q_home``.
   The single-joint model depends on the pose only through the joint's inertia ``M_jj(q)`` and its
   gravity stiffness ``dG_j/dq_j``; the poses where these are smallest and largest (and
   ``q_home``) bracket the sample and are the ones every candidate is checked on.
2. **Velocity loop.** For each observer ratio, the largest ``beta2`` (bisection in log scale) for
   which, at every checked pose, the velocity loop (broken at the current command, without the
   gravity stiffness, a slow mode the position loop closes) is stable and
   has phase margin >= ``pm``, gain margin >= ``gm``, peak |S| <= ``s_max``, and its crossover stays below the
   current-loop bandwidth / ``current_ratio``, and either below ``resonance_ratio`` times the
   first anti-resonance of the gear (the drive tuner's rule) or above ``above_resonance_ratio``
   times the first resonance (where the motor sees its rotor alone and the gear mode lies inside
   the loop's bandwidth); and ``h2 beta2 <= h_omega_max``, ``h2 omega_o2 <= h_omega_o_max``
   (sampling). The ratio giving the highest crossover wins.
3. **Position loop.** Likewise the largest ``beta1`` for which the position loop (broken at the
   velocity command, lifted to 2 ms) and the whole loop (broken at the current command) meet
   ``pm`` and ``gm``, the whole loop ``peak |S| <= s_max``, and ``h1 beta1 <= h_omega_max``,
   ``h1 omega_o1 <= h_omega_o_max``. The result maximises the position-loop bandwidth.

Each bandwidth is searched on a log grid from the top, then refined by bisection (with an elastic
gear the feasible set need not be an interval). A target
no bandwidth meets raises :class:`TuningError` naming the joint and the limit that binds.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import qmc

from ..control.rules import cascade_beta1_max
from ..errors import AdrcarmError, ConfigError
from .margins import Margins, frequency_grid, margins_of
from .models import JointPlant, b0_of, harmonic_response, joint_loops, joint_plant, spectral_radius

__all__ = ["TuneTargets", "TuningError", "JointTuning", "Tuning", "tune", "tuned_toml", "check_tuned_toml",
           "check_tuning", "ChannelCheck", "check_channels", "checked_poses", "pose_sample"]


class TuningError(AdrcarmError, ValueError):
    """No bandwidth meets the targets on a joint; the message names the joint and the binding limit."""

    def __init__(self, joint: int, loop: str, limit: str, detail: str):
        self.joint, self.loop, self.limit = joint, loop, limit
        super().__init__(f"tune: joint {joint}: no {loop}-loop bandwidth meets the targets; binding "
                         f"limit: {limit} ({detail})")


@dataclass(frozen=True)
class TuneTargets:
    """Targets and limits (defaults: PM >= 45 deg, GM >= 6 dB, peak |S| <= 6 dB)."""

    pm_deg: float = 45.0
    gm_db: float = 6.0
    s_max_db: float = 6.0             # peak |S| below the first anti-resonance of the channel ...
    s_max_above_db: float | None = None   # ... and above it (None: s_max_db); :func:`check_channels`
    h_omega_max: float = 0.8          # h beta of a P law (dead-beat at 1, docs/controllers.md)
    h_omega_o_max: float = 1.0        # h omega_o of an observer (pole exp(-1) = 0.37)
    current_ratio: float = 1.5        # velocity crossover <= current bandwidth / 1.5
    resonance_ratio: float = 0.5      # velocity crossover <= 0.5 x first anti-resonance (0: off) ...
    above_resonance_ratio: float = 2.0  # ... or >= 2 x the first resonance (the gear mode inside the loop)
    velocity_observer_ratios: tuple = (0.1, 0.5, 2.0)   # omega_o2 / beta2 tried
    position_observer_ratios: tuple = (0.5, 2.0, 8.0)   # omega_o1 / beta1 tried
    grid: int = 8                     # log-grid points per search
    b0_inertia: str = "rotor+link"    # the J of b0 = zeta k_m / J in the tuned configuration
    n_poses: int = 32                 # Sobol sample size (a power of two)
    seed: int = 0
    omega_min: float = 1.0            # rad/s, below this a loop is not worth having
    bisection_steps: int = 3


@dataclass
class JointTuning:
    joint: int                        # 1-based
    kind: str                         # "adrc" or "pi"
    beta2: float                      # velocity-loop controller bandwidth (PI: beta3) [1/s]
    omega_o2: float | None
    beta1: float
    omega_o1: float | None
    velocity_margins: Margins         # worst over the poses
    position_margins: Margins
    loop_margins: Margins
    worst_pose: list
    binding_velocity: str
    binding_position: str


@dataclass
class Tuning:
    robot: str
    targets: TuneTargets
    joints: list                      # list[JointTuning] for ADRC and PI
    poses: np.ndarray                 # the checked poses
    wall_time_s: float = 0.0
    circle: dict = field(default_factory=dict)
    zeta: dict = field(default_factory=dict)   # kind -> the zeta of b0 = zeta k_m / J the tuning used

    def by_kind(self, kind: str) -> list:
        return [t for t in self.joints if t.kind == kind]


def _poses(robot, t: TuneTargets) -> np.ndarray:
    """q_home, then a scrambled Sobol sample of the joint ranges (``n_poses = 0``: q_home alone)."""
    if t.n_poses == 0:
        return np.asarray(robot.q_home, float)[None, :]
    m = int(round(math.log2(max(2, t.n_poses))))
    x = qmc.Sobol(d=robot.n, scramble=True, seed=t.seed).random_base2(m)
    lo, hi = np.asarray(robot.q_min, float), np.asarray(robot.q_max, float)
    return np.vstack([np.asarray(robot.q_home, float), qmc.scale(x, lo, hi)])


def _checked_poses(robot, j: int, sample: np.ndarray) -> np.ndarray:
    """q_home and the poses of extreme inertia and gravity stiffness of joint ``j``."""
    M = np.array([robot.mass_matrix(q)[j, j] for q in sample])
    g = []
    for q in sample:
        e = np.zeros(robot.n)
        e[j] = 1e-6
        g.append((robot.gravity(q + e)[j] - robot.gravity(q - e)[j]) / 2e-6)
    g = np.array(g)
    idx = sorted({0, int(np.argmin(M)), int(np.argmax(M)), int(np.argmin(g)), int(np.argmax(g))})
    return sample[idx]


pose_sample = _poses
checked_poses = _checked_poses


@dataclass(frozen=True)
class ChannelCheck:
    """The linear constraints of a controller over joint channels (the worst over them): ``ok``,
    ``why`` (the first limit missed, or "margins met"), the largest closed-loop pole radius
    ``rho``, the smallest PM [deg] and GM [dB] of the loop at the current command, and its largest
    |S| [dB] below and above each channel's first anti-resonance; ``checked`` channels were checked
    (a failing check stops at the first channel that fails). With ``proxy_omega`` the linear
    accuracy proxies too (NaN otherwise): ``load_gain`` the largest |load torque -> link position
    error| [rad / (N m)] at those frequencies, ``noise_gain`` the largest |encoder noise -> current
    command| [A / motor rad] on the grid, each the worst over the channels."""

    ok: bool
    why: str
    rho: float
    phase_margin_deg: float
    gain_margin_db: float
    s_below_db: float
    s_above_db: float
    checked: int
    load_gain: float = math.nan
    noise_gain: float = math.nan

    def as_dict(self) -> dict:
        return {k: (v if not isinstance(v, float) or math.isfinite(v) else None)
                for k, v in dataclasses.asdict(self).items()}


def check_channels(kind: str, cfg, channels, targets: TuneTargets, n_freq: int = 100,
                   stop_at_first: bool = True, proxy_omega=None) -> ChannelCheck:
    """The frequency-domain constraints of ``kind`` with ``cfg`` on each ``(joint, b0, JointPlant)`` of
    ``channels`` (every joint at every sampled pose): the whole sampled closed loop stable (pole
    radius ``rho < 1``), and the loop broken at the current command with every other loop closed
    (:meth:`~adrcarm.analysis.models.JointLoops.full_response`, the loop ``adrcarm analyze``
    reports) meets PM >= ``pm_deg``, GM >= ``gm_db``, peak |S| <= ``s_max_db`` below the channel's
    first anti-resonance ``sqrt(K / M_link)`` and <= ``s_max_above_db`` above it (a rigid channel has
    no anti-resonance: all of it is "below"). ``stop_at_first``: return at the first channel that
    fails (the cheap rejection); otherwise the worst over all of them. ``proxy_omega`` [rad/s]: the
    frequencies of the load-torque proxy (:class:`ChannelCheck`), from the same closed-loop response."""
    t = targets
    po = np.atleast_1d(np.asarray([] if proxy_omega is None else proxy_omega, float))
    load_w = noise_w = -math.inf if po.size else math.nan
    s_hi_max = t.s_max_db if t.s_max_above_db is None else t.s_max_above_db
    rho_w, pm_w, gm_w, slo_w, shi_w = 0.0, math.inf, math.inf, -math.inf, -math.inf
    why, n = None, 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for joint, b0, p in channels:
            n += 1
            L = joint_loops(kind, cfg, float(b0), p)
            rho = L.spectral_radius()
            rho_w = max(rho_w, rho)
            if not rho < 1.0:
                why = why or f"joint {joint}: closed loop unstable (pole radius {rho:.3f})"
                pm_w, gm_w = -math.inf, -math.inf
                if stop_at_first:
                    break
                continue
            w = frequency_grid(p.h, n_freq)
            full = L.full_response(np.append(w, math.pi / p.h))
            nw = len(w)
            Lw = full["L"][:nw]
            if po.size:              # a call of its own: python-control sorts the frequencies it is given
                load_w = max(load_w, float(np.abs(L.full_response(po)["load"]).max()))
                noise_w = max(noise_w, float(np.abs(full["noise"][:nw]).max()))
            m = margins_of(Lw, w, nyquist=(math.pi / p.h, full["L"][nw]))
            S = 20 * np.log10(np.abs(1.0 / (1.0 + Lw)))
            below = w < p.antiresonance
            s_lo = float(S[below].max()) if below.any() else -math.inf
            s_hi = float(S[~below].max()) if (~below).any() else -math.inf
            pm_w, gm_w = min(pm_w, m.phase_margin_deg), min(gm_w, m.gain_margin_db)
            slo_w, shi_w = max(slo_w, s_lo), max(shi_w, s_hi)
            bad = None
            if m.phase_margin_deg < t.pm_deg:
                bad = f"phase margin {m.phase_margin_deg:.1f} < {t.pm_deg:g} deg"
            elif m.gain_margin_db < t.gm_db:
                bad = f"gain margin {m.gain_margin_db:.1f} < {t.gm_db:g} dB"
            elif s_lo > t.s_max_db:
                bad = f"peak |S| below the anti-resonance {s_lo:.1f} > {t.s_max_db:g} dB"
            elif s_hi > s_hi_max:
                bad = f"peak |S| above the anti-resonance {s_hi:.1f} > {s_hi_max:g} dB"
            if bad:
                why = why or f"joint {joint}: {bad}"
                if stop_at_first:
                    break
    return ChannelCheck(why is None, why or "margins met", rho_w, pm_w, gm_w, slo_w, shi_w, n, load_w, noise_w)


def _worst(ms: list) -> Margins:
    return Margins(min(m.gain_margin_db for m in ms), min(m.phase_margin_deg for m in ms),
                   min(m.delay_margin_s for m in ms), max(m.crossover_rad_s for m in ms),
                   min(m.phase_crossover_rad_s for m in ms), max(m.peak_sensitivity_db for m in ms))


def _set(cfg, j: int, **vals):
    """``cfg`` with joint ``j`` of each per-joint field set (other joints unchanged)."""
    rep = {}
    for k, v in vals.items():
        a = np.array(getattr(cfg, k), float)
        a[j] = v
        rep[k] = a
    return dataclasses.replace(cfg, **rep)


def _search(ok, lo: float, hi: float, grid: int, steps: int):
    """Largest x in [lo, hi] with ok(x): a log grid of ``grid`` points scanned from the top (the
    feasible set need not be an interval: with an elastic gear a loop can be feasible well below
    the resonance and again well above it), then bisection between the highest feasible point and
    the next grid point above it. Returns (x, reason the next larger value fails) or (None, reason
    at lo)."""
    xs = np.geomspace(lo, hi, grid)
    reason = "sampling limit"
    fails = []
    for i in range(grid - 1, -1, -1):
        good, why = ok(xs[i])
        if good:
            break
        reason = why
        fails.append((xs[i], why))
    else:
        return None, _summarise(fails)
    if i == grid - 1:
        return float(xs[i]), "sampling limit"
    a, b = math.log(xs[i]), math.log(xs[i + 1])
    for _ in range(steps):
        m = 0.5 * (a + b)
        good, why = ok(math.exp(m))
        if good:
            a = m
        else:
            b, reason = m, why
    return math.exp(a), reason


def _summarise(fails) -> str:
    """'limit (at x1-x2 1/s); other limit (at x3 1/s)': which limit failed where on the grid."""
    import re

    groups: dict = {}
    for x, why in fails:
        key = re.split(r" [-\d(]", why, maxsplit=1)[0]
        groups.setdefault(key, []).append((x, why))
    parts = []
    for key, items in sorted(groups.items(), key=lambda kv: -len(kv[1])):
        xs = [x for x, _ in items]
        rng = f"{min(xs):.3g}" if len(xs) == 1 else f"{min(xs):.3g}-{max(xs):.3g}"
        parts.append(f"{items[0][1]} (and so on, at {rng} 1/s)" if len(items) > 1 else f"{items[0][1]} (at {rng} 1/s)")
    return "; ".join(parts)


class _JointTuner:
    def __init__(self, kind, cfg, b0, plants, targets: TuneTargets, joint: int):
        self.kind, self.cfg, self.b0, self.plants, self.t, self.j = kind, cfg, b0, plants, targets, joint
        self.w = frequency_grid(plants[0].h, 120)
        self.wf = np.append(self.w, math.pi / plants[0].h)

    def _first(self, i):
        """Check the pose that failed last first next time (most candidates fail on one pose)."""
        if i:
            self.plants.insert(0, self.plants.pop(i))

    def _velocity(self, cfg):
        ok, why, ms, i = self._velocity_at(cfg)
        if not ok:
            self._first(i)
        return ok, why, ms

    def _velocity_at(self, cfg):
        ms = []
        t = self.t
        for i, p in enumerate(self.plants):
            # the velocity loop without the gravity stiffness: that slow mode (a few rad/s, unstable
            # when g_q < 0) is the position loop's to close; left in, it makes the velocity open loop
            # unstable and its Bode margins meaningless. The whole loop keeps it (stage 3).
            L = joint_loops(self.kind, cfg, self.b0, dataclasses.replace(p, g_q=0.0))
            m = margins_of(L.L_v, self.w)
            ms.append(m)
            rho = L.velocity_spectral_radius()
            if rho >= 1.0:
                return False, f"velocity loop unstable (pole radius {rho:.3f})", ms, i
            if m.phase_margin_deg < t.pm_deg:
                return False, f"phase margin {m.phase_margin_deg:.1f} < {t.pm_deg:g} deg", ms, i
            if m.gain_margin_db < t.gm_db:
                return False, f"gain margin {m.gain_margin_db:.1f} < {t.gm_db:g} dB", ms, i
            if m.peak_sensitivity_db > t.s_max_db:
                return False, f"peak |S| {m.peak_sensitivity_db:.1f} > {t.s_max_db:g} dB", ms, i
            if m.crossover_rad_s > p.omega_c / t.current_ratio:
                return False, (f"current-loop bandwidth: crossover {m.crossover_rad_s:.0f} > "
                               f"{p.omega_c:.0f}/{t.current_ratio:g} rad/s"), ms, i
            if (t.resonance_ratio > 0 and t.resonance_ratio * p.antiresonance < m.crossover_rad_s
                    < t.above_resonance_ratio * p.resonance):
                return False, (f"gear resonance: crossover {m.crossover_rad_s:.0f} rad/s between "
                               f"{t.resonance_ratio:g} x anti-resonance {p.antiresonance:.0f} and "
                               f"{t.above_resonance_ratio:g} x resonance {p.resonance:.0f} rad/s"), ms, i
        return True, "margins met", ms, 0

    def _position(self, cfg):
        r = self._position_at(cfg)
        if not r[0]:
            self._first(r[4])
        return r[:4]

    def _position_at(self, cfg):
        ms_p, ms_l = [], []
        t = self.t
        for i, p in enumerate(self.plants):
            L = joint_loops(self.kind, cfg, self.b0, p)
            rho = spectral_radius(L.closed_p)
            if rho >= 1.0:
                return False, f"whole loop unstable (pole radius {rho:.3f})", ms_p, ms_l, i
            mp = margins_of(L.L_p, self.w[self.w < math.pi / L.L_p.dt])
            G, N = L.lifted_closed_loop()
            H = harmonic_response(G[:N, :N], N, self.wf, p.h)[0, 0]
            Lf = -H / (1.0 + H)
            ml = margins_of(Lf[:-1], self.w, nyquist=(self.wf[-1], Lf[-1]))
            ms_p.append(mp)
            ms_l.append(ml)
            for name, m in (("position loop", mp), ("whole loop", ml)):
                if m.phase_margin_deg < t.pm_deg:
                    return False, f"{name} phase margin {m.phase_margin_deg:.1f} < {t.pm_deg:g} deg", ms_p, ms_l, i
                if m.gain_margin_db < t.gm_db:
                    return False, f"{name} gain margin {m.gain_margin_db:.1f} < {t.gm_db:g} dB", ms_p, ms_l, i
            if ml.peak_sensitivity_db > t.s_max_db:
                return False, f"peak |S| {ml.peak_sensitivity_db:.1f} > {t.s_max_db:g} dB", ms_p, ms_l, i
        return True, "margins met", ms_p, ms_l, 0

    def _fastest(self, loop: str, key: str, observer_key: str, h_name: str, ratios, cfg0, evaluate,
                 cap: tuple | None = None, context: str = ""):
        """The largest gain ``key`` of joint ``j`` (with the observer at ``ratio x`` it, for each
        ADRC observer ratio) that ``evaluate`` accepts, over the ratios the one whose loop crosses
        over fastest: ``(gain, why it stops there, ratio, config, evaluate's margins...)``.
        ``evaluate(cfg)`` is :meth:`_velocity` or :meth:`_position`; ``h_name`` the loop's period
        (``h2``, ``h1``); ``cap = (value, rule)`` a bound of a rule the configuration must pass
        besides the sampling limits. Raises TuningError naming the loop when no gain is accepted
        at any ratio, with the upper end of the range it searched (the sampling limit or the cap's
        rule) and ``context`` (what set the cap)."""
        t, j, adrc = self.t, self.j, self.kind != "pi"
        h = getattr(cfg0, h_name)
        best, top = None, None
        for r in (ratios if adrc else (None,)):
            def cfg_of(w, r=r):
                c = _set(cfg0, j, **{key: w})
                return _set(c, j, **{observer_key: r * w}) if adrc else c
            hi, limit = t.h_omega_max / h, f"sampling limit {h_name} beta"
            if adrc and t.h_omega_o_max / (r * h) < hi:
                hi = t.h_omega_o_max / (r * h)
            if cap is not None and cap[0] < hi:
                hi, limit = cap
            top = f"the {limit} = {hi:.3g} 1/s" if limit.startswith("cascade") else f"the {limit}"
            if hi <= t.omega_min:
                if best is None:
                    best = (None, f"{limit} = {hi:.3g} 1/s, at or below {t.omega_min:g} 1/s", r)
                continue
            x, why = _search(lambda w: evaluate(cfg_of(w))[:2], t.omega_min, hi, t.grid, t.bisection_steps)
            if x is None:
                if best is None:
                    best = (None, why, r)
                continue
            margins = evaluate(cfg_of(x))[2:]
            wc = _worst(margins[0]).crossover_rad_s
            if best is None or best[0] is None or wc > best[3]:
                best = (x, why if x < hi * 0.999 else limit, r, wc, cfg_of(x), *margins)
        if best[0] is None:
            raise TuningError(j + 1, loop, best[1], f"searched {key} from {t.omega_min:g} 1/s up to "
                             f"{top or 'the sampling limit'}{context}")
        return best[:3] + best[4:]

    def run(self) -> JointTuning:
        t, j = self.t, self.j
        adrc = self.kind != "pi"
        beta2, why_v, r2, cfg, ms_v = self._fastest("velocity", "beta2" if adrc else "beta3", "omega_o2", "h2",
                                                    t.velocity_observer_ratios, self.cfg, self._velocity)
        # the cascade rule every loaded configuration passes (control.rules): beta1 <= beta_v / zeta,
        # kept a little inside so that the file's 6 significant digits still pass it
        v = "beta2" if adrc else "beta3"
        cap = (float(cascade_beta1_max(cfg, "adrc" if adrc else "pi")[j]) * (1 - 1e-4),
               f"cascade rule beta1 <= {v} / zeta")
        # a position loop no gain up to the cap closes names what set the cap: the velocity loop's
        # bandwidth and the limit that stopped it there
        context = f"; the velocity loop stops at {v} = {beta2:.3g} 1/s: above it, {why_v}"
        beta1, why_p, r1, cfg, mp, ml = self._fastest("position", "beta1", "omega_o1", "h1",
                                                      t.position_observer_ratios, cfg, self._position, cap,
                                                      context)
        mv, mpw, mlw = _worst(ms_v), _worst(mp), _worst(ml)
        worst = int(np.argmin([m.phase_margin_deg for m in ml]))
        return JointTuning(j + 1, "adrc" if adrc else "pi", beta2, r2 * beta2 if adrc else None, beta1,
                           r1 * beta1 if adrc else None, mv, mpw, mlw, worst, why_v, why_p), cfg


def tune(robot, targets: TuneTargets | None = None, kinds=("adrc", "pi"), joints=None, nominal=None,
         plant_options=None, start=None) -> Tuning:
    """Tune ``kinds`` on every joint of the plant model ``robot`` (see the module doc): ``b0`` from
    ``nominal`` (default ``robot``), the joint plants with ``plant_options`` (default rigid, current
    loop, friction, one tick of command delay). :func:`adrcarm.experiments.arm_models` gives the
    robots and options of a robot name and plant preset, :func:`adrcarm.experiments.scenario_models`
    those of a scenario. ``start``: kind -> the configuration the tuning starts from (a scenario's
    controller; default the defaults), whose other gains (and zeta) it keeps."""
    from .analyze import controller_config

    t0 = time.perf_counter()
    targets = targets or TuneTargets()
    nominal = robot if nominal is None else nominal
    opts = plant_options or {"elastic": None, "current_loop": True, "friction": True, "delay_ticks": 1}
    sample = _poses(robot, targets)
    joints = range(robot.n) if joints is None else joints
    out, zeta = [], {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for kind in kinds:
            cfg = (start or {}).get(kind)
            cfg = controller_config("adrc-leso" if kind == "adrc" else "pi", None, robot.n) if cfg is None else \
                dataclasses.replace(cfg, eso="linear_exact") if kind == "adrc" else cfg
            # b0 from the joint's inertia at q_home (rotor + link), for both controllers: bandwidth
            # parameterisation assumes b0 = b; with the rotor alone (Table 2) the loop gain is
            # b / b0 = J_m / J times smaller (0.13 on the UR5's shoulder) and no bandwidth is what it says
            cfg = dataclasses.replace(cfg, b0_inertia=targets.b0_inertia)
            if kind == "adrc":
                cfg = dataclasses.replace(cfg, law="linear")
            b0 = b0_of(cfg, nominal)
            zeta[kind] = [float(z) for z in cfg.zeta]
            for j in joints:
                qs = _checked_poses(robot, j, sample)
                plants = [joint_plant(robot, j, q, **opts) for q in qs]
                jt, cfg = _JointTuner("adrc-leso" if kind == "adrc" else "pi", cfg, float(b0[j]), plants,
                                      targets, j).run()
                jt.worst_pose = qs[jt.worst_pose].tolist() if isinstance(jt.worst_pose, int) else jt.worst_pose
                out.append(jt)
    return Tuning(robot.name, targets, out, sample, time.perf_counter() - t0, zeta=zeta)


def _toml_value(v) -> str:
    """A gains-table value (number, string, bool, list of numbers) as TOML."""
    import json

    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(float(v)) if isinstance(v, float) else str(v)


def tuned_toml(tuning: Tuning, base: dict | None = None) -> str:
    """A controller TOML (``[adrc]`` and ``[pi]``) that ``adrcarm run --config`` accepts; ``base``:
    kind -> the gains table the tuning started from (a scenario's), whose keys the tuning does not
    set are written too, so that the file stands alone (an arm of other than six joints needs them)."""
    def arr(xs):
        return "[" + ", ".join(f"{x:.6g}" for x in xs) + "]"

    def kept(kind, table_lines):
        have = {ln.split("=", 1)[0].strip() for ln in table_lines if "=" in ln}
        return [f"{k} = {_toml_value(v)}   # as the tuning's starting table"
                for k, v in (base or {}).get(kind, {}).items() if k not in have and k != "eso"]

    t = tuning.targets
    where = (f"the worst of {len(tuning.poses)} poses (q_home + a Sobol sample)" if len(tuning.poses) > 1
             else "q_home")
    lines = [f"# Tuned by adrcarm tune for {tuning.robot}: phase margin >= {t.pm_deg:g} deg, gain margin >= "
             f"{t.gm_db:g} dB, peak |S| <= {t.s_max_db:g} dB at {where};",
             f"# h beta <= {t.h_omega_max:g}, h omega_o <= {t.h_omega_o_max:g}, "
             f"velocity crossover <= current bandwidth / {t.current_ratio:g}"
             + (f" and <= {t.resonance_ratio:g} x the first gear anti-resonance or >= "
                f"{t.above_resonance_ratio:g} x its resonance." if t.resonance_ratio else "."),
             "# Use: adrcarm run circle --config THIS_FILE --out DIR (docs/analysis.md)."]
    a = tuning.by_kind("adrc")

    def zeta_line(kind):     # the zeta the tuned b0 used: the file says what the gains assume
        z = tuning.zeta.get(kind)
        return [] if z is None else [f"zeta = {arr(z)}   # b0 = zeta k_m / J (the tuning's b0)"]
    if a:
        lines += ["", "[adrc]", 'eso = "linear_exact"          # linear ESOs, exact discretisation',
                  'law = "linear"', f'b0_inertia = "{t.b0_inertia}"   # b0 = zeta k_m / J, J at q_home',
                  *zeta_line("adrc"),
                  f"beta1 = {arr(x.beta1 for x in a)}      # position controller bandwidth [1/s]",
                  f"omega_o1 = {arr(x.omega_o1 for x in a)}   # position observer bandwidth [rad/s]",
                  f"beta2 = {arr(x.beta2 for x in a)}      # velocity controller bandwidth [1/s]",
                  f"omega_o2 = {arr(x.omega_o2 for x in a)}   # velocity observer bandwidth [rad/s]"]
        lines += kept("adrc", lines[lines.index("[adrc]"):])
    p = tuning.by_kind("pi")
    if p:
        lines += ["", "[pi]", f'b0_inertia = "{t.b0_inertia}"', *zeta_line("pi"),
                  f"beta1 = {arr(x.beta1 for x in p)}      # position P [1/s]",
                  f"beta3 = {arr(x.beta2 for x in p)}      # velocity P [1/s]"]
        lines += kept("pi", lines[lines.index("[pi]"):])
    return "\n".join(lines) + "\n"


def check_tuned_toml(text: str, n: int, file, robot: str, kinds=("adrc", "pi")) -> None:
    """Load each table of ``text`` (what :func:`tuned_toml` gives) as ``adrcarm run --config``
    will (:func:`~adrcarm.control.load_controller_config`, every rule of :mod:`adrcarm.control.rules`
    included), in memory, before any file is written. Raises :class:`ConfigError` naming ``file``
    as not written and tuned for ``robot``, the key as the file spells it (``[pi] beta1`` is
    ``pi.beta1``; a key the file leaves at its default is said to be one), the value and the bound."""
    import tomllib

    from ..control import load_controller_config

    data = tomllib.loads(text)
    for kind in kinds:
        table = data.get(kind, {})
        try:
            load_controller_config(str(file), kind, n=n, table=table)
        except ConfigError as exc:
            key = exc.key.split(".", 1)[-1]
            where = "" if key in table else f"; {exc.key} is not set in the tuned file, so its default applies"
            raise ConfigError(f"{file} (not written)", exc.key, exc.value,
                              f"{exc.expected}{where} (tuned for {robot})") from None


def check_tuning(robot, nominal, tuning: Tuning, config_path, plant_options, kinds=("adrc", "pi")) -> dict:
    """Re-check the tuned gains as ``adrcarm`` loads them (``load_controller_config``) on every
    checked pose: worst margins per joint and controller."""
    from .analyze import controller_config

    out = {}
    sample = tuning.poses
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for kind in kinds:
            cfg = controller_config(kind, config_path, robot.n)
            b0 = b0_of(cfg, nominal)
            mk = "adrc-leso" if (kind == "adrc" and cfg.eso == "linear_exact") else kind
            for j in range(robot.n):
                t = _JointTuner(mk, cfg, float(b0[j]),
                                [joint_plant(robot, j, q, **plant_options) for q in _checked_poses(robot, j, sample)],
                                tuning.targets, j)
                okv, whyv, mv = t._velocity(cfg)
                okp, whyp, mp, ml = t._position(cfg)
                out[(kind, j + 1)] = {"velocity": _worst(mv), "position": _worst(mp) if mp else None,
                                      "loop": _worst(ml) if ml else None, "ok": okv and okp,
                                      "why": whyv if not okv else whyp}
    return out
