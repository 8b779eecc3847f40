"""Batches against runs one by one, where a tick's time goes, and the ceiling of SIMD across runs.

Three measurements, each interleaved over ``--repeat`` rounds with medians printed:

1. **Throughput** (simulated s per wall s per core, and per CPU s of this process): ``B`` runs
   (seeds 0 .. B-1 of one controller on one plant preset) in one ``simulate_batch`` call against
   the same ``B`` runs through ``simulate`` one after the other, for B = 1, 8, 64; the ratio is
   the median of each round's ratio.

2. **The tick's profile** (CPU us per tick, one run): the whole tick (a ``simulate`` call less
   the cost of a run of one tick, per tick), the plant's step alone (``kernels.step`` replayed on
   the run's own commands), of it the rigid-body terms (``rbd.crba`` + ``rbd.nonlinear_effects``,
   once per tick in the ``frozen`` and ``multirate`` schemes) and the friction's linearisation
   (``frozen``), the substeps (the step less those), the controller's tasks (replayed on the
   run's own samples), the sample, record and check (replayed), and the rest (the tick less
   those parts); and the parts together in one compiled loop.

3. **The ceiling of SIMD across runs** (``frozen`` scheme, the paper preset): the part of a tick
   that is the same arithmetic for every run with no branch on the data -- the 16 substeps, each
   a few scalar rows per joint and two triangular solves -- run over ``B`` runs laid out as a
   structure of arrays with the innermost loop over the runs, calling the plant's own scalar
   kernels (``kernels.current_quadrature``, ``current_quadrature_switch``, ``_elastic_row``) per
   run, against the same loop with the runs outermost. Both give every run bitwise the same
   numbers (checked here: the order of each run's operations is unchanged), so the ratio is what
   vectorising that part could gain; Amdahl's law on the profile of 2. bounds what it gains on a
   whole tick. This is a measurement of the ceiling, not a second engine: nothing in the package
   calls it.

Run: ``python benchmarks/bench_batch.py [--seconds 0.25] [--repeat 5] [--controller adrc]
[--sizes 1,8,64]``.
"""

from __future__ import annotations

import argparse
import math
import re
import statistics
import time

import numpy as np
from numba import njit

from adrcarm.experiments.experiment import PLANTS, Experiment
from adrcarm.plant import kernels as kn
from adrcarm.robot import rbd
from adrcarm.scenario.run import build_run
from adrcarm.sim import simulate, simulate_batch
from adrcarm.sim.simulator import plant_kernels

DT = 2e-4
med = statistics.median


def build(controller, plant, seed=0):
    p, c, ref, _ = build_run(Experiment(controller=controller, plant=plant, seed=seed, w=2.0).spec())
    return p, c, ref


# ------------------------------------------------------------------ 1. throughput
def one_by_one(runs, seconds):
    t, tc = time.perf_counter(), time.process_time()
    for p, c, ref in runs:
        simulate(p, c, ref, duration=seconds)
    return time.perf_counter() - t, time.process_time() - tc


def batched(runs, seconds):
    t, tc = time.perf_counter(), time.process_time()
    out = simulate_batch([r[0] for r in runs], [r[1] for r in runs], [r[2] for r in runs],
                         duration=seconds)
    wall, cpu = time.perf_counter() - t, time.process_time() - tc
    assert all(not isinstance(r, Exception) for r in out)
    return wall, cpu


# ------------------------------------------------------------------ 2. the tick's profile
@njit
def _replay_step(step, model, state, i_cmd, load, noise, dt):
    for k in range(i_cmd.shape[0]):
        step(model, state, i_cmd[k], load[k], noise[k], dt)


@njit
def _replay_rigid(ch, wk, q, qd, M, nle):
    for k in range(q.shape[0]):
        rbd.crba(ch, wk, q[k], wk.zero, M)
        rbd.nonlinear_effects(ch, wk, q[k], qd[k], nle)


@njit
def _replay_friction(friction, on_link, fr, qd, thetad, lin):
    """The frozen scheme's linearisation (kernels._frozen_tick's first loop) on recorded speeds."""
    n = qd.shape[1]
    for k in range(qd.shape[0]):
        for j in range(n):
            Fj, Dj, Fm, Dm = kn._gear_friction(friction, on_link, fr, j, qd[k, j], thetad[k, j])
            lin[0, j] = Fj - Dj * qd[k, j]
            lin[1, j] = Dj
            lin[2, j] = Fm - Dm * thetad[k, j]
            lin[3, j] = Dm


@njit
def _replay_tasks(m0, task0, m1, task1, m2, task2, params, state, Y):
    for k in range(Y.shape[0]):
        y = Y[k]
        if m0 > 0 and k % m0 == 0:
            task0(params, state, k, y)
        if m1 > 0 and k % m1 == 0:
            task1(params, state, k, y)
        if m2 > 0 and k % m2 == 0:
            task2(params, state, k, y)


@njit
def _replay_bookkeeping(measure, record, check, model, state, noise_y, y, i_cmd, load, q_ref, speed_limit,
                        out_sig):
    """The engine's per-tick bookkeeping alone: the sample, the record and the check."""
    for k in range(noise_y.shape[0]):
        measure(model, state, noise_y[k], y)
        record(model, state, y, i_cmd[k], load[k], out_sig[k])
        check(model, state, q_ref[k], speed_limit, 1.0)


@njit
def _replay_together(measure, step, record, check, model, state, noise_y, noise_i, i_cmd, load, q_ref,
                     speed_limit, out_sig, y, m0, task0, m1, task1, m2, task2, params, cstate, Y, dt):
    """The parts above in one loop, in the tick's order (no probes, no hold): what they cost
    together, against the sum of their costs alone and the engine's tick."""
    for k in range(noise_y.shape[0]):
        measure(model, state, noise_y[k], y)
        if m0 > 0 and k % m0 == 0:
            task0(params, cstate, k, Y[k])
        if m1 > 0 and k % m1 == 0:
            task1(params, cstate, k, Y[k])
        if m2 > 0 and k % m2 == 0:
            task2(params, cstate, k, Y[k])
        record(model, state, y, i_cmd[k], load[k], out_sig[k])
        step(model, state, i_cmd[k], load[k], noise_i[k], dt)
        check(model, state, q_ref[k], speed_limit, 1.0)


def cpu(f, *args, **kw):
    t = time.process_time()
    f(*args, **kw)
    return time.process_time() - t


def profile(controller, plant, seconds):
    """CPU s per tick of the parts of a tick (a dict; ``set-up``: a run's own cost outside its
    ticks, CPU s of a run of one tick), measured once."""
    p, c, ref = build(controller, plant)
    N = int(round(seconds / DT)) + 1
    setup = cpu(simulate, p, c, ref, duration=0.0)
    t = time.process_time()
    res = simulate(p, c, ref, duration=seconds)
    tick = (time.process_time() - t - setup) / (N - 1)
    sig = {k: np.ascontiguousarray(res[k]) for k in ("q", "qd", "q_motor", "qd_motor", "i_cmd", "y_motor")}
    m = p.model
    K = plant_kernels(p)
    out = {"tick": tick, "set-up": setup}
    # the step alone, on the run's commands
    p.reset(ref.q[0])
    _, noise = p.draw_noise(N)
    noise = np.ascontiguousarray(noise).reshape(N, m.n)
    load = np.zeros_like(sig["i_cmd"])
    _replay_step(K.step, m, p.state, sig["i_cmd"][:2], load[:2], noise[:2], DT)
    p.reset(ref.q[0])
    out["step"] = cpu(_replay_step, K.step, m, p.state, sig["i_cmd"], load, noise, DT) / N
    # the rigid-body terms once per tick at the recorded states
    M, nle = np.zeros((m.n, m.n)), np.zeros(m.n)
    wk = p.state.work
    _replay_rigid(m.chain, wk, sig["q"][:2], sig["qd"][:2], M, nle)
    out["crba+rnea"] = cpu(_replay_rigid, m.chain, wk, sig["q"], sig["qd"], M, nle) / N
    if m.scheme == kn.SCHEME_FROZEN:
        thd = np.ascontiguousarray(sig["qd_motor"] / m.eta)
        lin = np.zeros((4, m.n))
        _replay_friction(m.friction, m.friction_on_link, m.fr, sig["qd"][:2], thd[:2], lin)
        out["friction lin."] = cpu(_replay_friction, m.friction, m.friction_on_link, m.fr, sig["qd"], thd,
                                   lin) / N
    else:
        out["friction lin."] = 0.0
    out["substeps"] = out["step"] - out["crba+rnea"] - out["friction lin."]
    # the controller's tasks on the run's samples
    cc = c.compiled()
    slots = []
    for _, period, fn in cc.tasks:
        slots += [int(round(period / DT)), fn]
    while len(slots) < 6:
        slots += [0, cc.tasks[0][2]]
    c.reset(sig["y_motor"][0].copy())
    _replay_tasks(*slots, cc.params, cc.state, sig["y_motor"][:2])
    c.reset(sig["y_motor"][0].copy())
    out["tasks"] = cpu(_replay_tasks, *slots, cc.params, cc.state, sig["y_motor"]) / N
    ny, _ = p.draw_noise(N)
    ny = np.ascontiguousarray(ny).reshape(N, m.n)
    out_sig = np.zeros((N, len(p.SIGNALS), m.n))
    y = np.zeros(m.n)
    q_ref = np.ascontiguousarray(ref.q[:N])
    lim = np.full(m.n, np.inf)
    _replay_bookkeeping(K.measure, K.record, K.check, m, p.state, ny[:2], y, sig["i_cmd"], load, q_ref, lim,
                        out_sig)
    out["sample+record+check"] = cpu(_replay_bookkeeping, K.measure, K.record, K.check, m, p.state, ny, y,
                                     sig["i_cmd"], load, q_ref, lim, out_sig) / N
    out["rest"] = tick - out["step"] - out["tasks"] - out["sample+record+check"]
    p.reset(ref.q[0])
    c.reset(sig["y_motor"][0].copy())
    args = (K.measure, K.step, K.record, K.check, m, p.state, ny, noise, sig["i_cmd"], load, q_ref, lim, out_sig,
            y, *slots, cc.params, cc.state, sig["y_motor"], DT)
    _replay_together(*(a[:2] if isinstance(a, np.ndarray) and a.shape[:1] == (N,) else a for a in args))
    p.reset(ref.q[0])
    c.reset(sig["y_motor"][0].copy())
    out["together"] = cpu(_replay_together, *args) / N
    return out


# ------------------------------------------------------------------ 3. the SIMD ceiling
@njit
def _frozen_substeps(nsub, h, sw, f, c, kt, K, D_g, M, nle, lin, tau_load, i_c0, i_c, q0, qd0, th0, thd0, i0,
                     out, q, qd, th, thd, i, arm, tau, r_m, P_m, x, L, a):
    """The frozen scheme's substeps of every recorded tick ``k`` (the leading axis of the inputs)
    for every run ``b`` (the trailing axis), the innermost loop over the runs: per run the
    operations of kernels._frozen_tick's substep loop in its order (the current over the substep,
    the elastic rows, kernels._factor at the first substep, kernels._substitute, kernels._advance),
    from the recorded state of the tick's start; ``out[k]`` the end state ``(q, qd, theta,
    theta', i)``."""
    n, B = q.shape
    for k in range(M.shape[0]):
        for j in range(n):
            for b in range(B):
                q[j, b] = q0[k, j, b]
                qd[j, b] = qd0[k, j, b]
                th[j, b] = th0[k, j, b]
                thd[j, b] = thd0[k, j, b]
                i[j, b] = i0[k, j, b]
        for sub in range(nsub):
            for j in range(n):
                for b in range(B):
                    s = sw[b]
                    if sub < s:
                        im, i[j, b] = kn.current_quadrature(i[j, b], i_c0[k, j, b], c[kn._DECAY, j, b],
                                                            c[kn._PHI, j, b])
                    elif sub == s:
                        im, i[j, b] = kn.current_quadrature_switch(
                            i[j, b], i_c0[k, j, b], i_c[k, j, b], f[b], c[kn._DECAY_A, j, b], c[kn._PHI_A, j, b],
                            c[kn._DECAY_B, j, b], c[kn._PHI_B, j, b])
                    else:
                        im, i[j, b] = kn.current_quadrature(i[j, b], i_c[k, j, b], c[kn._DECAY, j, b],
                                                            c[kn._PHI, j, b])
                    Dj = lin[k, 1, j, b]
                    Dm = lin[k, 3, j, b]
                    arm[j, b], tau[j, b], r_m[j, b], P_m[j, b] = kn._elastic_row(
                        h[b], c[kn._GEAR_HC, j, b], c[kn._MOTOR_P0, j, b], kt[j, b], K[j, b], D_g[j, b],
                        th[j, b], q[j, b], thd[j, b], qd[j, b], im, lin[k, 0, j, b] + Dj * qd[j, b], Dj,
                        lin[k, 2, j, b] + Dm * thd[j, b], Dm, tau_load[j, b])
            if sub == 0:   # kernels._factor, the runs innermost
                for r in range(n):
                    for s_ in range(r + 1):
                        for b in range(B):
                            a[b] = M[k, r, s_, b] + (arm[r, b] if r == s_ else 0.0)
                        for m in range(s_):
                            for b in range(B):
                                a[b] -= L[r, m, b] * L[s_, m, b]
                        if r == s_:
                            for b in range(B):
                                L[r, r, b] = math.sqrt(a[b])
                        else:
                            for b in range(B):
                                L[r, s_, b] = a[b] / L[s_, s_, b]
            for r in range(n):   # kernels._substitute, the runs innermost
                for b in range(B):
                    a[b] = tau[r, b] - nle[k, r, b]
                for m in range(r):
                    for b in range(B):
                        a[b] -= L[r, m, b] * x[m, b]
                for b in range(B):
                    x[r, b] = a[b] / L[r, r, b]
            for r in range(n - 1, -1, -1):
                for b in range(B):
                    a[b] = x[r, b]
                for m in range(r + 1, n):
                    for b in range(B):
                        a[b] -= L[m, r, b] * x[m, b]
                for b in range(B):
                    x[r, b] = a[b] / L[r, r, b]
            for j in range(n):   # kernels._advance (elastic)
                for b in range(B):
                    dv = h[b] * x[j, b]
                    qd[j, b] += dv
                    q[j, b] += h[b] * qd[j, b]
                    thd[j, b] += (h[b] * r_m[j, b] + c[kn._GEAR_HC, j, b] * dv) / P_m[j, b]
                    th[j, b] += h[b] * thd[j, b]
        for j in range(n):
            for b in range(B):
                out[k, 0, j, b] = q[j, b]
                out[k, 1, j, b] = qd[j, b]
                out[k, 2, j, b] = th[j, b]
                out[k, 3, j, b] = thd[j, b]
                out[k, 4, j, b] = i[j, b]


@njit
def _frozen_reference(model, state, nsub, h, c, q, qd, th, thd, i, ic0, ic, out):
    """kernels._frozen_tick itself from each recorded tick's start (its own CRBA, RNEA and
    linearisation), the end states into ``out`` ``(T, 5, n)``: what the loop above must match."""
    for k in range(q.shape[0]):
        for j in range(model.n):
            state.q[j] = q[k, j]
            state.qd[j] = qd[k, j]
            state.theta[j] = th[k, j]
            state.thetad[j] = thd[k, j]
            state.i[j] = i[k, j]
            state.i_c0[j] = ic0[k, j]
            state.i_c[j] = ic[k, j]
            state.tau_load[j] = 0.0
        kn._frozen_tick(model, state, nsub, h, c)
        for j in range(model.n):
            out[k, 0, j] = state.q[j]
            out[k, 1, j] = state.qd[j]
            out[k, 2, j] = state.theta[j]
            out[k, 3, j] = state.thetad[j]
            out[k, 4, j] = state.i[j]


def _soa(arrays):
    """Per-run arrays stacked on a trailing runs axis (C order: the runs contiguous)."""
    return np.ascontiguousarray(np.stack(arrays, axis=-1))


def ceiling_inputs(B, ticks):
    """The frozen substeps' inputs of ``ticks`` recorded ticks of ``B`` paper-preset ADRC runs
    (seeds 0 .. B-1), on a trailing runs axis: the tick's ``M`` and bias (rbd at the recorded
    state), the friction's linearisation at the recorded speeds, the commands, the states."""
    seconds = (ticks + 1) * DT
    per = {}
    fixed = {}
    for s in range(B):
        p, c, ref = build("adrc", "paper", seed=s)
        res = simulate(p, c, ref, duration=seconds)
        m, st = p.model, p.state
        assert m.scheme == kn.SCHEME_FROZEN and m.elastic
        kn._constants(m, st, DT)
        q, qd = res["q"][:ticks], res["qd"][:ticks]
        th, thd = res["q_motor"][:ticks] / m.eta, res["qd_motor"][:ticks] / m.eta
        i_c = np.clip(res["i_cmd"][:ticks], -m.i_peak, m.i_peak)
        Ms, nles, lins = np.zeros((ticks, m.n, m.n)), np.zeros((ticks, m.n)), np.zeros((ticks, 4, m.n))
        for k in range(ticks):
            rbd.crba(m.chain, st.work, q[k], st.work.zero, Ms[k])
            rbd.nonlinear_effects(m.chain, st.work, q[k], qd[k], nles[k])
            _replay_friction(m.friction, m.friction_on_link, m.fr, qd[k:k + 1], thd[k:k + 1], lins[k])
        for key, v in (("M", Ms), ("nle", nles), ("lin", lins), ("ic0", np.roll(i_c, 1, axis=0)), ("ic", i_c),
                       ("q", q), ("qd", qd), ("th", th), ("thd", thd), ("i", res["i"][:ticks])):
            per.setdefault(key, []).append(np.ascontiguousarray(v))
        for key, v in (("c", st.consts.copy()), ("kt", m.kt), ("K", m.K), ("D_g", m.D_g)):
            fixed.setdefault(key, []).append(v)
        nsub = int(st.consts[kn._SCALARS, 2])
        if s == 0:
            ref_out = np.zeros((ticks, 5, m.n))
            _frozen_reference(m, st, nsub, st.consts[kn._SCALARS, 0], st.consts, q, qd, th, thd,
                              np.ascontiguousarray(res["i"][:ticks]), np.roll(i_c, 1, axis=0), i_c, ref_out)
            fixed["reference"] = ref_out
    reference = fixed.pop("reference")
    per = {k: _soa(v) for k, v in per.items()}
    fixed = {k: _soa(v) for k, v in fixed.items()}
    fixed["reference"] = reference
    c = fixed["c"]
    fixed["h"] = np.ascontiguousarray(c[kn._SCALARS, 0])
    fixed["sw"] = np.ascontiguousarray(c[kn._SWITCH, 0].astype(np.int64))
    fixed["f"] = np.ascontiguousarray(c[kn._SWITCH, 1])
    return nsub, fixed, per


def ceiling_call(nsub, fixed, per, sel):
    """The arguments of :func:`_frozen_substeps` for the runs ``sel`` (a slice), and its output."""
    take = lambda a: np.ascontiguousarray(a[..., sel])
    T, _, n, _ = per["lin"].shape
    nb = len(range(per["q"].shape[-1])[sel])
    out = np.zeros((T, 5, n, nb))
    work = [np.zeros((n, nb)) for _ in range(10)] + [np.zeros((n, n, nb)), np.zeros(nb)]
    args = ([nsub] + [take(fixed[k]) for k in ("h", "sw", "f", "c", "kt", "K", "D_g")]
            + [take(per[k]) for k in ("M", "nle", "lin")] + [np.zeros((n, nb))]
            + [take(per[k]) for k in ("ic0", "ic", "q", "qd", "th", "thd", "i")] + [out] + work)
    return args, out


def vector_instructions(fn):
    """``(packed, scalar)``: the double-precision arithmetic instructions (add, sub, mul, div,
    sqrt, fused) on 4-wide registers (ymm) and on one number (sd) in ``fn``'s compiled code
    (numba's ``inspect_asm``, every signature): whether LLVM vectorised its loops."""
    asm = "\n".join(fn.inspect_asm().values())
    op = r"v(?:add|sub|mul|div|sqrt|f\w*madd\w*|f\w*msub\w*)"
    return len(re.findall(op + r"pd\s+%ymm", asm)), len(re.findall(op + r"sd\b", asm))


def simd_ceiling(B, ticks, repeat):
    """``(runs outermost s, runs innermost s, median ratio, bitwise equal, substeps)``: the frozen
    substeps of ``ticks`` recorded ticks of ``B`` runs, one run per call (B calls, the runs axis of
    length 1) against all runs in one call (the runs innermost), CPU time, interleaved rounds.
    ``bitwise equal``: every run's end states the same both ways, and run 0's those of
    kernels._frozen_tick itself."""
    nsub, fixed, per = ceiling_inputs(B, ticks)
    outer = [ceiling_call(nsub, fixed, per, slice(b, b + 1)) for b in range(B)]
    inner = ceiling_call(nsub, fixed, per, slice(0, B))
    time_outer = lambda: sum(cpu(_frozen_substeps, *args) for args, _ in outer)
    time_inner = lambda: cpu(_frozen_substeps, *inner[0])
    time_outer(), time_inner()        # compile both signatures' work once
    equal = (all(np.array_equal(out[..., 0], inner[1][..., b]) for b, (_, out) in enumerate(outer))
             and np.array_equal(fixed["reference"], inner[1][..., 0]))
    to, ti = [], []
    for _ in range(repeat):
        to.append(time_outer())
        ti.append(time_inner())
    return med(to), med(ti), med(a / b for a, b in zip(to, ti)), equal, nsub


def amdahl(prof, r):
    """Print what a batch could gain on a whole tick (Amdahl's law) if the vectorisable parts ran
    ``r`` times faster (or at no cost) and the rest as today: the substeps alone, and the substeps
    with the rigid-body terms and the friction's linearisation; each with the parts' shares of the
    whole tick (the remainder not vectorised) and of the parts measured alone (the remainder spread
    over them in proportion: the larger share a vectorisable part can have)."""
    gain = lambda f, r: 1.0 / (1.0 - f + f / r)
    need = lambda f: f"{f / (f - 0.5):.1f}" if f > 0.5 else "none"
    print("Amdahl's law on a whole tick: the speed-up of a batch if the parts named ran at the ratio "
          f"{r:.2f} measured above / at no cost; 'ratio for 2x' is what those parts would need")
    print("(the ratio is the frozen substeps'; the rigid preset's multirate substeps evaluate the friction's "
          "exp and tanh in every substep, which numba without SVML does not vectorise)")
    print(f"{'plant':6s} {'vectorised':48s} {'share':>7s} {'at ratio':>9s} {'no cost':>8s} {'ratio for 2x':>13s}")
    for pl in PLANTS:
        t = med(prof[pl, "tick"])
        alone = t - med(prof[pl, "rest"])
        sub = med(prof[pl, "substeps"])
        rig = med(prof[pl, "crba+rnea"]) + med(prof[pl, "friction lin."])
        for name, part in (("substeps", sub), ("substeps + rigid-body + friction", sub + rig)):
            for basis, tot in (("tick", t), ("parts", alone)):
                f = part / tot
                print(f"{pl:6s} {name + ' (of the ' + basis + ')':48s} {f:7.1%} {gain(f, r):8.2f}x "
                      f"{1 / (1 - f):7.2f}x {need(f):>13s}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=0.25, help="simulated s per run")
    ap.add_argument("--repeat", type=int, default=5, help="interleaved rounds (medians)")
    ap.add_argument("--controller", default="adrc")
    ap.add_argument("--sizes", default="1,8,64")
    ap.add_argument("--ceiling-ticks", type=int, default=100, help="recorded ticks of the SIMD ceiling")
    ap.add_argument("--skip", default="", help="comma-separated parts to skip: throughput,profile,ceiling")
    args = ap.parse_args(argv)
    skip = set(filter(None, args.skip.split(",")))
    sizes = [int(s) for s in args.sizes.split(",")]
    if "throughput" not in skip:
        runs = {pl: [build(args.controller, pl, seed=s) for s in range(max(sizes))] for pl in PLANTS}
        for pl in PLANTS:     # compile or load the loop and the batch of this structure
            one_by_one(runs[pl][:1], 0.01)
            batched(runs[pl][:2], 0.01)
        rows = {}
        for _ in range(args.repeat):
            for pl in PLANTS:
                for B in sizes:
                    w1, c1 = one_by_one(runs[pl][:B], args.seconds)
                    wb, cb = batched(runs[pl][:B], args.seconds)
                    rows.setdefault((pl, B), []).append((w1, c1, wb, cb))
        print(f"throughput, {args.controller}, {args.seconds:g} s per run: simulated s per wall s "
              f"(per CPU s), one by one against one batch; ratio = median of each round's batch/one-by-one")
        print(f"{'plant':6s} {'B':>3s} {'one by one':>16s} {'batch':>16s} {'ratio':>6s} {'(cpu)':>6s}")
        for pl in PLANTS:
            for B in sizes:
                r = rows[pl, B]
                sim = B * args.seconds
                print(f"{pl:6s} {B:3d} {sim / med(x[0] for x in r):8.1f} ({sim / med(x[1] for x in r):5.1f}) "
                      f"{sim / med(x[2] for x in r):8.1f} ({sim / med(x[3] for x in r):5.1f}) "
                      f"{med(x[0] / x[2] for x in r):6.3f} {med(x[1] / x[3] for x in r):6.3f}")
    prof = {}
    if "profile" not in skip:
        for pl in PLANTS:
            profile(args.controller, pl, 0.01)     # compile the replays
        for _ in range(args.repeat):
            for pl in PLANTS:
                for key, v in profile(args.controller, pl, args.seconds).items():
                    prof.setdefault((pl, key), []).append(v)
        parts = ("crba+rnea", "friction lin.", "substeps", "tasks", "sample+record+check", "rest")
        print(f"the tick's profile, {args.controller}, CPU us per tick (share of the tick), medians:")
        print(f"{'plant':6s} {'tick':>7s} {'step':>7s} " + " ".join(f"{k:>19s}" for k in parts))
        for pl in PLANTS:
            t = med(prof[pl, "tick"])
            cells = " ".join(f"{med(prof[pl, k]) * 1e6:10.2f} ({med(prof[pl, k]) / t:5.1%})" for k in parts)
            print(f"{pl:6s} {t * 1e6:7.2f} {med(prof[pl, 'step']) * 1e6:7.2f} {cells}")
        print("the parts in one compiled loop (tick order, no probes): " + ", ".join(
            f"{pl} {med(prof[pl, 'together']) * 1e6:.2f} us ({med(prof[pl, 'together']) / med(prof[pl, 'tick']):.0%} "
            f"of the tick)" for pl in PLANTS))
        print("(rest: the tick less its parts measured alone -- the hold, the probes, the loop, the per-tick Python work of a run (its noise and load tables, its result's arrays) and what the parts cost more together than alone; a run's fixed set-up outside its ticks, CPU ms: "
              + ", ".join(f"{pl} {med(prof[pl, 'set-up']) * 1e3:.1f}" for pl in PLANTS) + ")")
    if "ceiling" not in skip:
        print(f"the ceiling across runs, the frozen scheme's substeps of {args.ceiling_ticks} recorded ticks "
              f"per run (paper preset), CPU us per run-tick; ratio = median of each round's")
        print(f"{'B':>3s} {'runs outermost':>15s} {'runs innermost':>15s} {'ratio':>6s} {'bitwise':>8s}")
        ratios = {}
        for B in sizes:
            if B < 2:
                continue
            to, ti, ratios[B], equal, nsub = simd_ceiling(B, args.ceiling_ticks, args.repeat)
            rt = B * args.ceiling_ticks
            print(f"{B:3d} {to / rt * 1e6:15.2f} {ti / rt * 1e6:15.2f} {ratios[B]:6.2f} {str(equal):>8s}")
        packed, scalar = vector_instructions(_frozen_substeps)
        print(f"(its compiled code: {packed} packed 4-wide double instructions, {scalar} scalar ones)")
        if prof and ratios:
            amdahl(prof, max(ratios.values()))

if __name__ == "__main__":
    main()
