"""``adrcarm tune --kind``: the gains that are most accurate on the paper's circle under margins.

A controller kind's per-joint gains are its default table's (Table 2, the paper's PI, the
industrial cascade's rule) times scale factors of each joint's own (:data:`KNOBS`): a bandwidth
scale per loop, the two observers' bandwidth scales, the industrial PI's integral time, the
current-command low-pass and a notch near the joint's first anti-resonance (:data:`NOTCH`: on or
off, its centre, depth and width). The linear checks of joint ``j`` (its channels at its sampled poses)
depend on joint ``j``'s gains alone, so the constraints separate by joint:

1. **per joint**, the linear search (:func:`joint_frontier`, no simulation): Optuna's
   multi-objective TPE over the joint's knobs, the margins as its constraint
   (:func:`adrcarm.analysis.tune.check_channels` on the joint's channels: closed loop stable, PM,
   GM, peak |S| below and above the first anti-resonance), the two objectives the load-torque
   proxy (the largest |load torque -> link position error| at :data:`PROXY_OMEGA`, smallest) and
   the worst PM (largest). Every setting that meets the margins is kept, with its proxies and the
   encoder-noise gain (|encoder noise -> current command|, largest on the grid);
2. **the simulated search** over two knobs common to the joints: a PM floor (each joint takes
   its setting of the smallest proxy among those with worst PM >= the floor) and a weight of the
   noise gain against the load gain in that choice (:func:`_select`). Every candidate is thus
   made of settings that meet the margins; it is **scored** on the paper's circle at ``w = 2``
   over ``K`` paired noise seeds (the same seeds for every candidate and for the reference gains)
   through the compiled batch engine (:func:`adrcarm.study.worker.run_batch`, in this process or
   on a Dask cluster, :func:`adrcarm.study.executors.make_executor`): the median over the seeds of
   the maximum Cartesian error, plus (``path_test``, the default) the median of the ISO 9283 path
   characteristics of :data:`PATH_METRICS` on the test path with corners (scenario ``iso-path``,
   :func:`iso_spec`) over the same seeds, all in mm; the median RMS as tie-break; Optuna's TPE
   within a budget of simulated candidates (the safest and the proxy's best first);
3. **verified** before it is returned: the whole arm's check on every channel again (as the gains
   load), the circle at ``w = 2`` and ``w = 8`` on every seed without divergence and the hold test
   (:func:`adrcarm.scenario.stability.loop_stability`: the loop at rest at the circle's start pose
   ripples less than 5 % of the rated current). The best candidate that fails is dropped and the
   next best tried; none passing raises :class:`TuneFailed`.

Every simulated candidate is kept (:attr:`KindTuning.candidates`) with its worst margins, so the
trade-off of accuracy against robustness can be drawn (:func:`pareto_front`).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import AdrcarmError, ConfigError

__all__ = ["KNOBS", "NOTCH", "KINDS", "TunePlant", "Candidate", "KindTuning", "TuneFailed", "tune_kind", "gains_of",
           "run_spec", "pareto_front", "joint_frontier", "JointPoint", "iso_spec", "evaluate_iso", "ISO_COLUMNS", "evaluate_speeds", "tuned_table", "PATH_METRICS", "check_channels_of"]

#: the kinds ``--compare`` tunes to the same targets
KINDS = ("adrc", "adrc-leso", "industrial", "pi+ff")

#: the search space of each joint of each kind: (knob, low, high), each a log-uniform scale factor of
#: the default table's gain of that joint: ``velocity`` scales the velocity loop's gain,
#: ``position`` the position loop's relative to it (the position gain is ``position x velocity`` x
#: its default: the margins depend mostly on the ratio of the two loops), ``observer1`` /
#: ``observer2`` the position / velocity observer's bandwidth (``adrc``: ``beta01`` / ``beta03`` by
#: the factor, ``beta02`` / ``beta04`` by its square; ``adrc-leso``: ``omega_o1`` / ``omega_o2``),
#: ``delta1`` / ``delta2`` (``adrc``) the fal ESOs' linear-zone widths ``eso1_delta`` /
#: ``eso2_delta`` (a wider zone lowers the small-signal slope ``beta delta^(alpha-1)`` the margins
#: are checked at and leaves the gain at large errors as it was),
#: ``integral`` the industrial PI's integral time relative to ``1 / kv``; and the current-command
#: low-pass (:data:`LOWPASS_HZ`, or off). Each joint has its own values (the linear checks of a
#: joint depend on its gains alone)
KNOBS = {
    "adrc": (("velocity", 0.03, 1.5), ("position", 0.25, 2.0), ("observer1", 0.02, 4.0),
             ("observer2", 0.02, 4.0), ("delta1", 1.0, 1e4), ("delta2", 1.0, 1e4)),
    "adrc-leso": (("velocity", 0.03, 1.5), ("position", 0.25, 2.0), ("observer1", 0.02, 4.0),
                  ("observer2", 0.02, 4.0)),
    "industrial": (("velocity", 0.03, 1.5), ("position", 0.25, 2.0), ("integral", 0.5, 8.0)),
    "pi+ff": (("velocity", 0.03, 1.5), ("position", 0.25, 2.0)),
}
#: the frequencies [rad/s] of the per-joint accuracy proxy: the largest |load torque -> link
#: position error| there (the circle at w = 2 and its first harmonics)
PROXY_OMEGA = (2.0, 6.0, 20.0)
#: the current-command low-pass the search may switch on [Hz] (below 1 / (2 h2) = 2500 Hz)
LOWPASS_HZ = (50.0, 2400.0)
#: the current-command notch the per-joint search may switch on (the filter's first notch): its
#: centre as a factor of the joint's first anti-resonance (the lowest over its sampled poses), its
#: depth (linear gain at the centre) and its width as a factor of its centre, each log-uniform
NOTCH = {"ratio": (0.5, 2.0), "depth": (0.03, 0.5), "width": (0.2, 1.5)}

#: the ISO 9283 path characteristics of the test path with corners (``iso-path``) in the score, as
#: (row key, weight): the path accuracy AT_p and the cornering round-off CR [mm], added to the
#: circle's maximum error [mm] (the position deviations of a path with corners, in the circle's unit)
PATH_METRICS = (("iso_at_p_mm", 1.0), ("iso_cr_mm", 1.0))


class TuneFailed(AdrcarmError, RuntimeError):
    """No candidate met the margins and passed the verification; nothing is written."""


@dataclass(frozen=True)
class TunePlant:
    """The plant the gains are tuned on: a robot on a plant preset with dotted scenario overrides
    (``(("plant.command_delay_ticks", 0.25),)``, any key of a scenario file)."""

    robot: str = "jr605"
    preset: str = "paper"
    overrides: tuple = ()


def _arr(x) -> list:
    return [float(v) for v in np.broadcast_to(np.asarray(x, float), (6,))] if np.ndim(x) == 0 else [float(v) for v in x]


def gains_of(kind: str, base, x: dict) -> dict:
    """The gain table of ``kind`` for the knob values ``x`` (scale factors of the default
    configuration ``base``, each a number for every joint or a per-joint list; ``lowpass_hz`` 0 =
    off): per-joint lists, as a scenario's controller table or a controller TOML takes them."""
    n = len(np.atleast_1d(base.zeta))

    def f(name):
        return np.broadcast_to(np.asarray(x[name], float), (n,))

    def sc(name, factor):
        return [float(v) * float(k) for v, k in zip(np.broadcast_to(np.asarray(getattr(base, name), float), (n,)),
                                                     np.broadcast_to(factor, (n,)))]

    g: dict = {}
    v = f("velocity")
    if kind in ("adrc", "adrc-leso"):
        g["beta1"], g["beta2"] = sc("beta1", f("position") * v), sc("beta2", v)
        r1, r2 = f("observer1"), f("observer2")
        if kind == "adrc":      # fal ESOs (Eq. 19/20): beta01, beta03 ~ omega_o, beta02, beta04 ~ omega_o^2
            g.update(beta01=sc("beta01", r1), beta02=sc("beta02", r1 * r1), beta03=sc("beta03", r2),
                     beta04=sc("beta04", r2 * r2), eso1_delta=sc("eso1_delta", f("delta1")),
                     eso2_delta=sc("eso2_delta", f("delta2")))
        else:
            g.update(omega_o1=sc("omega_o1", r1), omega_o2=sc("omega_o2", r2))
    elif kind == "industrial":
        g["kp"], g["kv"] = sc("kp", f("position") * v), sc("kv", v)
        g["ti"] = sc("ti", f("integral") / v)       # the integral's corner follows kv
    elif kind in ("pi", "pi+ff"):
        g["beta1"], g["beta3"] = sc("beta1", f("position") * v), sc("beta3", v)
    else:
        raise ConfigError(None, "--kind", kind, f"one of {', '.join(KINDS)}")
    g["lowpass_hz"] = [float(u) for u in np.broadcast_to(np.asarray(x.get("lowpass_hz", 0.0), float), (n,))]
    if "notch_hz" in x:      # the first notch [Hz], 0 = off; off, its depth and width stay the defaults'
        hz = np.broadcast_to(np.asarray(x["notch_hz"], float), (n,))
        g["notch1_hz"] = [float(u) for u in hz]
        g["notch1_depth"] = [float(d) if u > 0 else float(b) for u, d, b in
                             zip(hz, f("notch_depth"), np.broadcast_to(base.notch1_depth, (n,)))]
        g["notch1_width"] = [float(w) if u > 0 else float(b) for u, w, b in
                             zip(hz, f("notch_width"), np.broadcast_to(base.notch1_width, (n,)))]
    return g


def default_x(kind: str) -> dict:
    """The knob values of the kind's default table (every scale 1, the low-pass and the notch off)."""
    return {k: 1.0 for k, _, _ in KNOBS[kind]} | {"lowpass_hz": 0.0, "notch_hz": 0.0, "notch_depth": 1.0,
                                                  "notch_width": 1.0}


def run_spec(plant: TunePlant, kind: str, gains: dict | None, w: float, seed: int):
    """The circle run of ``kind`` with ``gains`` (None: its default table) at ``w`` with noise seed
    ``seed`` on ``plant``: the paper's circle scenario with the plant's overrides."""
    from ..scenario import load_scenario_dict, resolve, set_dotted
    from .experiment import Experiment

    d = Experiment(controller=kind, plant=plant.preset, robot=plant.robot, w=w, seed=seed).scenario_dict()
    d = dict(d, controllers={kind.replace("+", ""): {"kind": kind, **(gains or {})}})
    for key, value in plant.overrides:
        d = set_dotted(d, key, value)
    _, source = load_scenario_dict("circle")
    return resolve(d, source).runs()[0]


@dataclass
class Candidate:
    """One checked candidate: knob values, gains, its linear check and, when simulated, the
    median (over the seeds) max / RMS Cartesian error [mm] on the circle at w = 2."""

    number: int
    x: dict
    gains: dict
    check: object                    # adrcarm.analysis.tune.ChannelCheck
    max_mm: float = math.nan
    rms_mm: float = math.nan
    peak_current_A: float = math.nan
    label: str = ""
    verified: str = ""               # "" (not tried), "passed", or why it failed
    path_mm: float = 0.0             # the median weighted ISO 9283 figures on iso-path [mm] (0: not scored)

    @property
    def score(self) -> float:
        """The search's objective [mm]: the circle's median max error plus the ISO path's part."""
        return self.max_mm + self.path_mm

    @property
    def simulated(self) -> bool:
        return math.isfinite(self.max_mm) or self.verified.startswith("diverged")

    def row(self) -> dict:
        c = self.check.as_dict()
        return {"number": self.number, "label": self.label, "feasible": self.check.ok,
                "worst_pm_deg": c["phase_margin_deg"], "worst_gm_db": c["gain_margin_db"],
                "s_below_db": c["s_below_db"], "s_above_db": c["s_above_db"], "rho": c["rho"],
                "max_mm": self.max_mm, "rms_mm": self.rms_mm, "peak_current_A": self.peak_current_A,
                "path_mm": self.path_mm, "score_mm": self.score, "verified": self.verified, **{f"x_{k}": v for k, v in self.x.items()}}


@dataclass
class KindTuning:
    kind: str
    plant: TunePlant
    targets: object
    seeds: tuple
    best: Candidate
    reference: Candidate             # the kind's default gains on the same plant and seeds
    candidates: list = field(default_factory=list)
    verification: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    simulations: int = 0


def _channels(plant: TunePlant, kind: str, targets):
    """``(joint, b0, JointPlant)`` of every joint at its checked poses (q_home and the poses of
    extreme inertia and gravity stiffness of the Sobol sample), q_home's first (most candidates
    fail there)."""
    from ..analysis.tune import checked_poses, pose_sample
    from ..scenario.stability import joint_channels

    spec = run_spec(plant, kind, None, 2.0, 0)
    true, *_ = joint_channels(spec.robot, spec.plant, spec.nominal, spec.controller, spec.source, spec.tick)
    sample = pose_sample(true, targets)
    by_pose: dict = {}
    for j in range(true.n):
        for q in checked_poses(true, j, sample):
            by_pose.setdefault(tuple(np.round(q, 12)), set()).add(j)
    out = []
    for q, js in by_pose.items():
        *_, ch = joint_channels(spec.robot, spec.plant, spec.nominal, spec.controller, spec.source, spec.tick, q)
        out += [(j + 1, ch[j][0], ch[j][1]) for j in sorted(js)]
    return out


def _config(kind: str, gains: dict):
    from ..control import kinds

    return kinds.get(kind).load_config(None, n=len(gains["lowpass_hz"]), table=gains)


class _Simulator:
    """Circle runs of candidates over the seeds: in this process (``workers = 0``) or on Dask."""

    def __init__(self, plant: TunePlant, seeds, workers: int, scheduler=None):
        self.plant, self.seeds, self.workers, self.scheduler = plant, tuple(seeds), workers, scheduler
        self._ex = None
        self.runs = 0

    def per_candidate(self, spec_of, gains_list: list) -> list[list[dict]]:
        """Per candidate the rows of its runs on every seed, ``spec_of(gains, seed)`` the run."""
        rows = self.run([spec_of(g, s) for g in gains_list for s in self.seeds])
        K = len(self.seeds)
        return [rows[i * K:(i + 1) * K] for i in range(len(gains_list))]

    def rows(self, kind: str, gains_list: list, w: float) -> list[list[dict]]:
        """Per candidate the rows of its circle runs at ``w`` on every seed."""
        return self.per_candidate(lambda g, s: run_spec(self.plant, kind, g, w, s), gains_list)

    def path(self, kind: str, gains_list: list) -> list[tuple[float, str]]:
        """Per candidate the median over the seeds of the weighted ISO 9283 figures of
        :data:`PATH_METRICS` on ``iso-path`` [mm] and "" or why a run failed."""
        out = []
        for rs in self.per_candidate(lambda g, s: iso_spec(self.plant, kind, g, s), gains_list):
            why = _failure(rs)
            out.append((math.inf, f"iso-path: {why}") if why else
                       (float(np.median([sum(r[k] * wgt for k, wgt in PATH_METRICS) for r in rs])), ""))
        return out

    def run(self, specs: list) -> list[dict]:
        """The rows of ``specs``, in their order."""
        from ..study.worker import run_batch

        keys = [f"c{i}" for i in range(len(specs))]
        self.runs += len(specs)
        if self.workers <= 1 and self.scheduler is None:
            rows = run_batch(specs, keys)
        else:
            from ..study.executors import make_executor

            if self._ex is None:
                self._ex = make_executor(self.workers, self.scheduler)
            k = max(1, self._ex.workers or self.workers)
            chunks = [(specs[i::k], keys[i::k]) for i in range(k) if specs[i::k]]
            by_key = {}
            for _batch, out, _ in self._ex.map_unordered(chunks):
                by_key.update({r["key"]: r for r in out})
            rows = [by_key[key] for key in keys]
        return rows

    def close(self):
        if self._ex is not None:
            self._ex.close()


def _failure(rows: list[dict]) -> str:
    """"" when every run of ``rows`` ended well, else the first failure's status and diagnosis."""
    bad = [r for r in rows if r.get("status") != "ok"]
    return f"{bad[0].get('status')}: {bad[0].get('diagnosis')}" if bad else ""


def _score(rows: list[dict]) -> tuple[float, float, float, str]:
    """(median max, median RMS Cartesian error [mm], median peak current [A], "" or why it failed)."""
    why = _failure(rows)
    if why:
        return math.inf, math.inf, math.inf, why
    mx = float(np.median([r["cartesian_max_error_mm"] for r in rows]))
    rms = float(np.median([r["cartesian_rms_error_mm"] for r in rows]))
    peak = float(np.median([max(v for k, v in r.items() if k.startswith("peak_current_A_")) for r in rows]))
    return mx, rms, peak, ""


def _violation(c, targets) -> float:
    """How far a check is from the margins (<= 0: met), in units of the targets: the sampler's
    constraint."""
    if c.ok:
        return -1.0
    if not c.rho < 1.0 or not math.isfinite(c.phase_margin_deg):
        return 10.0
    s_hi = targets.s_max_db if targets.s_max_above_db is None else targets.s_max_above_db
    return max(1e-3, (targets.pm_deg - c.phase_margin_deg) / max(1.0, targets.pm_deg),
               (targets.gm_db - c.gain_margin_db) / max(1.0, targets.gm_db),
               (c.s_below_db - targets.s_max_db) / max(1.0, targets.s_max_db),
               (c.s_above_db - s_hi) / max(1.0, s_hi))


def hold_check(plant: TunePlant, kind: str, gains: dict, seed: int) -> str | None:
    """The hold test at the circle's start pose (and the linear check there): None when it
    passes, else what is wrong."""
    from ..scenario.stability import loop_stability

    return loop_stability(run_spec(plant, kind, gains, 2.0, seed)).problem()


@dataclass
class JointPoint:
    """One checked setting of one joint: its knob values and the check of that joint's channels
    (with the accuracy proxies, :data:`PROXY_OMEGA`)."""

    joint: int                       # 1-based
    x: dict
    check: object                    # adrcarm.analysis.tune.ChannelCheck


def _joint_check(kind: str, base, channels_j, targets, joint: int, x: dict, full: bool):
    """The check of joint ``joint``'s channels with its knobs ``x`` (the other joints at their
    defaults: a joint's channel depends on its own gains alone)."""
    from ..analysis.tune import ChannelCheck, check_channels

    n = len(np.atleast_1d(base.zeta))
    xs = {k: [x[k] if i == joint - 1 else d for i in range(n)] for k, d in default_x(kind).items()}
    g = gains_of(kind, base, xs)
    try:
        cfg = _config(kind, g)
    except ConfigError as exc:       # outside the kind's rules (e.g. h1 beta >= 2): no loop to check
        return ChannelCheck(False, f"refused by the kind's rules: {exc}", math.inf, -math.inf,
                            -math.inf, math.inf, math.inf, 0)
    return check_channels(kind, cfg, channels_j, targets, stop_at_first=not full, proxy_omega=PROXY_OMEGA)


def joint_frontier(kind: str, channels_j, targets, joint: int, trials: int = 48, seed: int = 0,
                   explore: bool = False) -> list[JointPoint]:
    """Search joint ``joint``'s knobs (:data:`KNOBS`, and the low-pass) on its channels alone:
    Optuna's multi-objective TPE over (the load-torque proxy, smallest, and the worst PM, largest)
    with the margins as constraint, from the default gains and the same with both loops and the
    observers slowed. Returns every setting that meets the margins at the joint's poses (with
    ``explore`` the linearly stable ones that miss them too, fully checked)."""
    import optuna

    base = _config(kind, {"lowpass_hz": [0.0] * 6})
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # constraints_func / multi-objective: experimental warnings
        sampler = optuna.samplers.TPESampler(seed=seed + joint, multivariate=True, n_startup_trials=8,
                                             constraints_func=lambda tr: tr.user_attrs["violation"])
        study = optuna.create_study(directions=["minimize", "maximize"], sampler=sampler)
    names = [k for k, _, _ in KNOBS[kind]]
    f_ar = min(p.antiresonance for _, _, p in channels_j) / (2 * math.pi)   # the joint's first [Hz]
    starts = []
    for v, r, d in ([(1.0, 1.0, 1.0)] + [(1.0, 1.0, d) for d in (10.0, 100.0, 1000.0)]
                    + [(v, r, 1.0) for v in (0.5, 0.3, 0.15) for r in (1.0, 0.5, 0.25)]):
        x = {k: (v if k == "velocity" else r if k.startswith("observer") else d if k.startswith("delta") else 1.0)
             for k in names}
        if x not in starts:          # the observer factor is no knob of every kind
            starts.append(x)
            study.enqueue_trial(x | {"lowpass": False, "notch": False})
    out = []
    for _ in range(trials):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tr = study.ask()
            x = {k: tr.suggest_float(k, lo, hi, log=True) for k, lo, hi in KNOBS[kind]}
            x["lowpass_hz"] = (tr.suggest_float("lowpass_hz", *LOWPASS_HZ, log=True)
                               if tr.suggest_categorical("lowpass", [False, True]) else 0.0)
            x["notch_hz"], x["notch_depth"], x["notch_width"] = 0.0, 1.0, 1.0
            if math.isfinite(f_ar) and tr.suggest_categorical("notch", [False, True]):
                hz = f_ar * tr.suggest_float("notch_ratio", *NOTCH["ratio"], log=True)
                x["notch_hz"], x["notch_depth"] = hz, tr.suggest_float("notch_depth", *NOTCH["depth"], log=True)
                x["notch_width"] = max(1.0, hz * tr.suggest_float("notch_width", *NOTCH["width"], log=True))
        c = _joint_check(kind, base, channels_j, targets, joint, x, full=explore)
        tr.set_user_attr("violation", [_violation(c, targets)])
        load = math.log10(c.load_gain) if c.ok and c.load_gain > 0 else 10.0
        pm = c.phase_margin_deg if math.isfinite(c.phase_margin_deg) else -180.0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            study.tell(tr, [load, pm])
        if c.ok or (explore and c.rho < 1.0 and math.isfinite(c.load_gain)):
            out.append(JointPoint(joint, x, c))
    return out


def _frontier_job(args):
    """:func:`joint_frontier` in a worker process."""
    return joint_frontier(*args)


def _select(fronts: dict, pm_floor: float, noise_weight: float, feasible: bool = True) -> list[JointPoint]:
    """Per joint the setting with the smallest ``log10 load_gain + noise_weight log10 noise_gain``
    among those with worst PM >= ``pm_floor`` (none: the one of the largest PM); ``feasible``: among
    the settings that meet every margin (else among the stable ones that miss them)."""
    out = []
    for j in sorted(fronts):
        pts = [p for p in fronts[j] if p.check.ok == feasible]
        above = [p for p in pts if p.check.phase_margin_deg >= pm_floor]
        if not above:
            out.append(max(pts, key=lambda p: p.check.phase_margin_deg))
            continue
        out.append(min(above, key=lambda p: math.log10(p.check.load_gain)
                       + noise_weight * math.log10(max(p.check.noise_gain, 1e-300))))
    return out


def _combine(kind: str, base, points: list[JointPoint]):
    """The whole arm's knobs (per-joint lists), gains and check (the worst of the joints' checks:
    the channels are the same, each depending on its joint's gains alone)."""
    from ..analysis.tune import ChannelCheck

    x = {k: [p.x[k] for p in points] for k in points[0].x}
    cs = [p.check for p in points]
    bad = [c for c in cs if not c.ok]
    c = ChannelCheck(not bad, bad[0].why if bad else "margins met", max(c.rho for c in cs),
                     min(c.phase_margin_deg for c in cs), min(c.gain_margin_db for c in cs),
                     max(c.s_below_db for c in cs), max(c.s_above_db for c in cs), sum(c.checked for c in cs),
                     max(c.load_gain for c in cs), max(c.noise_gain for c in cs))
    return x, gains_of(kind, base, x), c


def tune_kind(kind: str, plant: TunePlant = TunePlant(), targets=None, *, budget: int = 24, seeds=(0, 1, 2),
              workers: int = 0, scheduler=None, sampler_seed: int = 0, explore: bool = False,
              batch: int = 4, max_checks: int | None = None, verify_speed: float = 8.0,
              joint_trials: int | None = None, hold_in_search: bool = False, path_test: bool = True,
              progress=None) -> KindTuning:
    """Tune ``kind`` on ``plant`` (module doc): per joint ``joint_trials`` linear checks (default
    ``max(16, 2 budget)``, at most ``max_checks`` in all), then at most ``budget`` simulated
    candidates (each on every seed). ``explore``: simulate candidates built of linearly stable
    settings that miss the margins as well (for the trade-off figure; they are never returned).
    ``hold_in_search``: run the hold test on every simulated candidate and tell the sampler (the
    CLI's choice: the arm that hunts at rest is common near the margins), else on the verified
    one alone. ``path_test``: score the ISO 9283 path test as well (module doc), else the circle
    alone. Raises :class:`TuneFailed` when no candidate passes."""
    import optuna

    from ..analysis.tune import TuneTargets

    t0 = time.perf_counter()
    targets = targets or TuneTargets(n_poses=8)
    if kind not in KNOBS:
        raise ConfigError(None, "--kind", kind, f"one of {', '.join(KNOBS)}")
    if budget < 1:
        raise ConfigError(None, "--budget", budget, "a whole number >= 1")
    say = progress or (lambda s: None)
    channels = _channels(plant, kind, targets)
    base = _config(kind, {"lowpass_hz": [0.0] * 6})
    n = len(np.atleast_1d(base.zeta))
    joint_trials = joint_trials or max(16, 2 * budget)
    if max_checks:
        joint_trials = max(1, min(joint_trials, max_checks // n))
    sim = _Simulator(plant, seeds, workers, scheduler)
    cands: list[Candidate] = []

    try:
        # the reference: the kind's default gains, fully checked and simulated on the same seeds
        x0 = default_x(kind)
        g0 = gains_of(kind, base, x0)
        c0 = check_channels_of(plant, kind, g0, targets)
        ref = Candidate(-1, x0, g0, c0, label="default")
        ref.max_mm, ref.rms_mm, ref.peak_current_A, why = _score(sim.rows(kind, [g0], 2.0)[0])
        if path_test and not why:
            ref.path_mm, why = sim.path(kind, [g0])[0]
        ref.verified = why and f"diverged: {why}"
        say(f"{kind}: default gains: worst PM {c0.phase_margin_deg:.1f} deg, max error {ref.max_mm:.4g} mm")

        # 1. per joint: the settings that meet the margins at its poses (independent: in parallel)
        jobs = [(kind, [c for c in channels if c[0] == j], targets, j, joint_trials, sampler_seed, explore)
                for j in range(1, n + 1)]
        if workers >= 2:
            from .._infra.process import map_unordered

            got: dict = {}
            map_unordered(_frontier_job, jobs, workers, lambda job, pts: got.__setitem__(job[3], pts))
        else:
            got = {job[3]: _frontier_job(job) for job in jobs}
        fronts = {j: got[j] for j in range(1, n + 1)}
        for j, pts in fronts.items():
            ok = [p for p in pts if p.check.ok]
            say(f"{kind}: joint {j}: {len(ok)} of {joint_trials} settings meet the margins"
                + (f" (worst PM {min(p.check.phase_margin_deg for p in ok):.1f}-"
                   f"{max(p.check.phase_margin_deg for p in ok):.1f} deg)" if ok else ""))
        short = [j for j, pts in fronts.items() if not any(p.check.ok for p in pts)]
        if short:
            raise TuneFailed(f"tune {kind}: no setting of joint(s) {', '.join(map(str, short))} met the margins "
                             f"(PM >= {targets.pm_deg:g} deg, GM >= {targets.gm_db:g} dB, peak |S| <= "
                             f"{targets.s_max_db:g} dB) in {joint_trials} linear checks each")

        # 2. the simulated search over two knobs common to the joints: the PM floor each joint's
        # setting must meet and the weight of the encoder-noise gain against the load-torque gain
        pm_hi = targets.pm_deg + 25.0
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        study = optuna.create_study(direction="minimize",
                                    sampler=optuna.samplers.TPESampler(seed=sampler_seed, n_startup_trials=4))
        study.enqueue_trial({"pm_floor": pm_hi, "noise": False})     # the safest: every joint its largest PM
        study.enqueue_trial({"pm_floor": targets.pm_deg, "noise": False})   # the proxy's best
        seen: dict = {}
        told: dict = {}              # candidate number -> the value the sampler was told
        simulated = asks = 0
        penalty = 10.0               # log10 of an error [mm] no simulated candidate reaches
        while simulated < budget and asks < 20 * budget:
            pending = []
            while len(pending) < min(batch, budget - simulated) and asks < 20 * budget:
                asks += 1
                tr = study.ask()
                phi = tr.suggest_float("pm_floor", targets.pm_deg, pm_hi)
                lam = tr.suggest_float("noise_weight", 0.01, 3.0, log=True) if tr.suggest_categorical(
                    "noise", [False, True]) else 0.0
                pts = _select(fronts, phi, lam)
                key = tuple(id(p) for p in pts)
                if key in seen:          # the same gains as a candidate already simulated
                    study.tell(tr, told.get(seen[key].number, penalty))
                    continue
                x, g, c = _combine(kind, base, pts)
                cand = Candidate(len(cands), {"pm_floor": phi, "noise_weight": lam} | x, g, c,
                                 label=f"PM floor {phi:.1f}, noise weight {lam:.3g}")
                cands.append(cand)
                seen[key] = cand
                pending.append((tr, cand))
            if not pending:
                break
            circle = sim.rows(kind, [c.gains for _, c in pending], 2.0)
            for (tr, cand), rows in zip(pending, circle):
                cand.max_mm, cand.rms_mm, cand.peak_current_A, why = _score(rows)
                if why:
                    cand.verified = f"diverged: {why}"
            scored = [cand for _, cand in pending if not cand.verified]
            if path_test and scored:         # the ISO path test of the candidates the circle kept
                for cand, (mm, why) in zip(scored, sim.path(kind, [c.gains for c in scored])):
                    cand.path_mm = mm
                    if why:
                        cand.verified = f"diverged: {why}"
            for tr, cand in pending:
                why = cand.verified
                v = math.log10(cand.score) if math.isfinite(cand.score) and cand.score > 0 else penalty
                if hold_in_search and not why:   # the sampler learns where the arm hunts at rest
                    problem = hold_check(plant, kind, cand.gains, seeds[0])
                    if problem:
                        cand.verified = f"hold test: {problem}"
                        v = max(v + 1.0, v / 2.0)       # worse than the same error without the limit cycle
                told[cand.number] = v
                study.tell(tr, v)
            simulated += len(pending)
            best = min((c for c in cands if c.check.ok and math.isfinite(c.score)), key=lambda c: c.score,
                       default=None)
            say(f"{kind}: {simulated}/{budget} simulated; best "
                + (f"{best.score:.4g} mm (circle {best.max_mm:.4g} mm"
                   + (f" + ISO path {best.path_mm:.4g} mm" if path_test else "")
                   + f", worst PM {best.check.phase_margin_deg:.1f} deg)" if best else "none yet"))
        if explore:                  # the front below the PM target: stable settings that miss the margins
            extra = []
            for phi in (targets.pm_deg - 10.0, targets.pm_deg - 20.0, targets.pm_deg - 30.0):
                if all(any(not p.check.ok for p in fronts[j]) for j in fronts):
                    x, g, c = _combine(kind, base, _select(fronts, phi, 0.0, feasible=False))
                    extra.append(Candidate(len(cands) + len(extra), {"pm_floor": phi, "noise_weight": 0.0} | x,
                                           g, c, label=f"explore, PM floor {phi:.1f}"))
            for cand, rows in zip(extra, sim.rows(kind, [c.gains for c in extra], 2.0) if extra else []):
                cand.max_mm, cand.rms_mm, cand.peak_current_A, why = _score(rows)
                if why:
                    cand.verified = f"diverged: {why}"
            cands += extra

        # 3. verification, best first; the first that passes is the result
        order = sorted((c for c in cands if c.check.ok and math.isfinite(c.score)),
                       key=lambda c: (c.score, c.rms_mm))
        chosen, verification = None, {}
        for cand in order:
            if cand.verified:            # failed the hold test already
                continue
            full = check_channels_of(plant, kind, cand.gains, targets)   # the whole arm, as loaded
            if not full.ok:
                cand.verified = f"full check: {full.why}"
                say(f"{kind}: candidate {cand.number} rejected: {cand.verified}")
                continue
            mx8, rms8, peak8, why = _score(sim.rows(kind, [cand.gains], verify_speed)[0])
            if why:
                cand.verified = f"circle at w = {verify_speed:g}: {why}"
                say(f"{kind}: candidate {cand.number} rejected: {cand.verified}")
                continue
            problem = hold_check(plant, kind, cand.gains, seeds[0])
            if problem:
                cand.verified = f"hold test: {problem}"
                say(f"{kind}: candidate {cand.number} rejected: {cand.verified}")
                continue
            cand.verified = "passed"
            cand.check = full
            chosen = cand
            verification = {"w2": {"max_mm": cand.max_mm, "rms_mm": cand.rms_mm},
                            f"w{verify_speed:g}": {"max_mm": mx8, "rms_mm": rms8, "peak_current_A": peak8},
                            "hold": "passed"}
            break
        if chosen is None:
            n_ok = len(order)
            # what stopped the most accurate one, so the user knows which limit to relax or what to raise
            why = f" (the most accurate, {order[0].max_mm:.4g} mm: {order[0].verified})" if n_ok else ""
            raise TuneFailed(f"tune {kind}: no candidate passed: {n_ok} of {len(cands)} simulated met the margins "
                             f"(PM >= {targets.pm_deg:g} deg, GM >= {targets.gm_db:g} dB, peak |S| <= "
                             f"{targets.s_max_db:g} dB)" + ("" if not n_ok else f", and each failed the verification{why}; "
                                                            "a larger --budget tries more candidates"))
        return KindTuning(kind, plant, targets, tuple(seeds), chosen, ref, cands, verification,
                          time.perf_counter() - t0, sim.runs)
    finally:
        sim.close()


def evaluate_speeds(plant: TunePlant, kind: str, gains: dict | None, seeds, speeds=(2.0, 4.0, 6.0, 8.0),
                    workers: int = 0, scheduler=None) -> dict:
    """Median (over ``seeds``) max / RMS Cartesian error [mm] and peak current [A] at each speed:
    ``{w: {"max_mm", "rms_mm", "peak_current_A", "failed"}}``."""
    sim = _Simulator(plant, seeds, workers, scheduler)
    try:
        out = {}
        for w in speeds:
            mx, rms, peak, why = _score(sim.rows(kind, [gains], w)[0])
            out[float(w)] = {"max_mm": mx, "rms_mm": rms, "peak_current_A": peak, "failed": why or None}
        return out
    finally:
        sim.close()


#: the ISO 9283 path characteristics ``--compare`` reports (the metrics layer's columns, mm and %)
ISO_COLUMNS = ("iso_at_p_mm", "iso_rt_p_mm", "iso_cr_mm", "iso_co_mm", "iso_av_pct", "iso_rv_pct", "iso_fv_mm_s")


def iso_spec(plant: TunePlant, kind: str, gains: dict | None, seed: int):
    """The ISO 9283 path test (scenario ``iso-path``: a rectangle with four exact-stop corners and
    a circle, three cycles at 0.1 m/s) of ``kind`` with ``gains`` on ``plant`` with noise seed ``seed``."""
    from ..scenario import load_scenario_dict, resolve, set_dotted

    d, source = load_scenario_dict("iso-path")
    d = dict(d, controllers={kind.replace("+", ""): {"kind": kind, **(gains or {})}}, robot={"name": plant.robot})
    for key, value in (("plant.preset", plant.preset), ("seed", int(seed))) + tuple(plant.overrides):
        d = set_dotted(d, key, value)
    return resolve(d, source).runs()[0]


def evaluate_iso(plant: TunePlant, kind: str, gains: dict | None, seeds, workers: int = 0, scheduler=None) -> dict:
    """Median over ``seeds`` of each ISO 9283 path characteristic (:data:`ISO_COLUMNS`) and of the
    max Cartesian error [mm] on the ISO path; ``failed``: why a run failed, else None."""
    sim = _Simulator(plant, seeds, workers, scheduler)
    try:
        rows, = sim.per_candidate(lambda g, s: iso_spec(plant, kind, g, s), [gains])
    finally:
        sim.close()
    why = _failure(rows)
    if why:
        return {"failed": why}
    out = {k: float(np.median([r[k] for r in rows])) for k in ISO_COLUMNS + ("cartesian_max_error_mm",)}
    return out | {"failed": None}


def pareto_front(points) -> np.ndarray:
    """Mask of the non-dominated ``(robustness, error)`` points: more robustness (worst PM) and
    less error are better; a point is dominated when another is at least as good in both and
    better in one. Non-finite points are never on the front."""
    p = np.asarray(points, float).reshape(-1, 2)
    ok = np.all(np.isfinite(p), axis=1)
    front = np.zeros(len(p), bool)
    for i in np.flatnonzero(ok):
        r, e = p[i]
        dom = ok & (p[:, 0] >= r) & (p[:, 1] <= e) & ((p[:, 0] > r) | (p[:, 1] < e))
        front[i] = not dom.any()
    return front


def tuned_table(kind: str, gains: dict) -> str:
    """The TOML table of ``gains`` under the kind's gain table (``[adrc]``, ``[pi]``,
    ``[industrial]``), with the keys that make the run the kind it was tuned as."""
    from ..control import kinds

    k = kinds.get(kind)
    lines = [f"[{k.table}]" + (f"   # for --controller {kind}" if k.table != kind else "")]
    for key, value in gains.items():
        lines.append(f"{key} = {_toml(value)}")
    return "\n".join(lines) + "\n"


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return f"{float(v):.6g}" if isinstance(v, float) else str(v)


def check_channels_of(plant: TunePlant, kind: str, gains: dict | None, targets):
    """The full linear check (every channel, worst margins, the accuracy proxies) of ``kind`` with
    ``gains`` (None: its default table) on ``plant``'s sampled poses."""
    from ..analysis.tune import check_channels

    cfg = _config(kind, gains or {"lowpass_hz": [0.0] * 6})
    return check_channels(kind, cfg, _channels(plant, kind, targets), targets, stop_at_first=False,
                          proxy_omega=PROXY_OMEGA)
