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

3. **The ceiling of vectorising across runs** (the paper preset): the parts of a tick that are
   the same arithmetic for every run with no branch on the data, over ``B`` runs laid out as a
   structure of arrays (the runs the trailing, contiguous axis) with the innermost loop over the
   runs, each run's operations in the package's order: the ``frozen`` scheme's 16 substeps (a
   few scalar rows per joint and two triangular solves; the plant's own scalar kernels
   ``kernels.current_quadrature``, ``current_quadrature_switch``, ``_elastic_row`` called per
   run), against the same loop one run at a time; and rbd's CRBA and RNEA (rbd's helpers with
   the runs innermost, for a chain of revolute joints about unit axes), against ``rbd.crba`` and
   ``rbd.nonlinear_effects`` one run at a time as the engine calls them. Every run's numbers are
   checked bitwise against the package's own functions (``kernels._frozen_tick``, ``rbd``), so
   the ratios are what vectorising those parts could gain within the project's rule; Amdahl's
   law on the profile of 2. bounds what they gain on a whole tick. These are measurements of the
   ceiling, second copies of loops kept here only to measure it: nothing in the package calls
   them.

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

from bench_sim import _replay_tasks   # the tasks replayed as the engine's loop calls them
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
def _replay_bookkeeping(measure, record, check, model, state, noise_y, y, i_cmd, load, q_ref, speed_limit,
                        out_sig):
    """The engine's per-tick bookkeeping alone: the sample, the record and the check."""
    for k in range(noise_y.shape[0]):
        measure(model, state, noise_y[k], y)
        record(model, state, y, i_cmd[k], load[k], out_sig[k])
        check(model, state, q_ref[k], speed_limit, 1.0)


@njit
def _replay_together(measure, step, record, check, model, state, noise_y, noise_i, i_cmd, load, q_ref,
                     speed_limit, out_sig, y, task0, m0, task1, m1, task2, m2, params, cstate, Y, dt):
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
    N = round(seconds / DT) + 1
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
        slots += [fn, round(period / DT)]
    while len(slots) < 6:
        slots += [cc.tasks[0][2], 0]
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


# the rigid-body terms across runs: rbd.crba and rbd.nonlinear_effects with the runs innermost
@njit
def _rigid_runs_inner(parent, e, axis, R0, P0, I, a0, q, qd, X, P, V, A, F, IC, Fc, tmp, acc, M, nle):
    """rbd's ``crba`` (no armature) then ``nonlinear_effects`` of every recorded tick ``t`` (the
    leading axis of ``q, qd, M, nle``) for every run ``b`` (the trailing axis of every array),
    each helper of rbd with an innermost loop over the runs and each run's operations in rbd's
    order -- for a chain of revolute joints about a unit axis of their frames (``e[k] >= 0``),
    which the benchmark asserts. ``parent, e`` are the chain's structure, shared by the runs."""
    nb = parent.shape[0]
    B = q.shape[-1]
    for t in range(q.shape[0]):
        # rbd._placements: X[k] the force transform of liMi (Rodrigues' formula per run)
        for k in range(nb):
            for b in range(B):
                ax0, ax1, ax2 = axis[k, 0, b], axis[k, 1, b], axis[k, 2, b]
                qk = q[t, k, b]
                cq, sq = math.cos(qk), math.sin(qk)
                vq = 1.0 - cq
                J00 = cq + vq * ax0 * ax0
                J01 = vq * ax0 * ax1 - sq * ax2
                J02 = vq * ax0 * ax2 + sq * ax1
                J10 = vq * ax1 * ax0 + sq * ax2
                J11 = cq + vq * ax1 * ax1
                J12 = vq * ax1 * ax2 - sq * ax0
                J20 = vq * ax2 * ax0 - sq * ax1
                J21 = vq * ax2 * ax1 + sq * ax0
                J22 = cq + vq * ax2 * ax2
                for r in range(3):
                    X[k, r, 0, b] = R0[k, r, 0, b] * J00 + R0[k, r, 1, b] * J10 + R0[k, r, 2, b] * J20
                    X[k, r, 1, b] = R0[k, r, 0, b] * J01 + R0[k, r, 1, b] * J11 + R0[k, r, 2, b] * J21
                    X[k, r, 2, b] = R0[k, r, 0, b] * J02 + R0[k, r, 1, b] * J12 + R0[k, r, 2, b] * J22
                    P[k, r, b] = P0[k, r, b]
            for s in range(3):
                for b in range(B):
                    px, py, pz = P[k, 0, b], P[k, 1, b], P[k, 2, b]
                    r0, r1, r2 = X[k, 0, s, b], X[k, 1, s, b], X[k, 2, s, b]
                    X[k, 0, s + 3, b] = 0.0
                    X[k, 1, s + 3, b] = 0.0
                    X[k, 2, s + 3, b] = 0.0
                    X[k, 3, s + 3, b] = r0
                    X[k, 4, s + 3, b] = r1
                    X[k, 5, s + 3, b] = r2
                    X[k, 3, s, b] = py * r2 - pz * r1
                    X[k, 4, s, b] = pz * r0 - px * r2
                    X[k, 5, s, b] = px * r1 - py * r0
        # rbd.crba
        for k in range(nb):
            for j in range(nb):
                for b in range(B):
                    M[t, k, j, b] = 0.0
            for r in range(6):
                for s in range(6):
                    for b in range(B):
                        IC[k, r, s, b] = I[k, r, s, b]
        for k in range(nb - 1, -1, -1):
            ek = e[k]
            for r in range(6):
                for b in range(B):
                    Fc[k, r, b] = IC[k, r, ek, b]
            for b in range(B):
                M[t, k, k, b] = 0.0 + Fc[k, ek, b]
            j = k
            while parent[j] >= 0:
                pj = parent[j]
                for r in range(6):
                    for b in range(B):
                        Fc[pj, r, b] = 0.0
                _add_force_to_parent_runs(X, j, Fc, pj, acc)
                j = pj
                for b in range(B):
                    m = Fc[j, e[j], b]
                    M[t, j, k, b] = m
                    M[t, k, j, b] = m
            p = parent[k]
            if p >= 0:
                for r in range(6):
                    k1 = 6 if r >= 3 else 3
                    for s in range(6):
                        for b in range(B):
                            acc[b] = 0.0
                        for m in range(k1):
                            for b in range(B):
                                acc[b] += X[k, r, m, b] * IC[k, m, s, b]
                        for b in range(B):
                            tmp[r, s, b] = acc[b]
                for r in range(6):
                    for s in range(r, 6):
                        k1 = 3 if s < 3 else 6
                        for b in range(B):
                            acc[b] = 0.0
                        for m in range(k1):
                            for b in range(B):
                                acc[b] += tmp[r, m, b] * X[k, s, m, b]
                        for b in range(B):
                            IC[p, r, s, b] += acc[b]
                            if s != r:
                                IC[p, s, r, b] += acc[b]
        # rbd.nonlinear_effects: rbd.rnea at zero acceleration (its placements again, as rbd does)
        for k in range(nb):
            p = parent[k]
            ek = e[k]
            for b in range(B):
                if p >= 0:
                    for r in range(3):
                        s_ = 0.0
                        for m in range(6):
                            s_ += X[k, m, r, b] * V[p, m, b]
                        V[k, r, b] = s_
                    for r in range(3, 6):
                        s_ = 0.0
                        for m in range(3, 6):
                            s_ += X[k, m, r, b] * V[p, m, b]
                        V[k, r, b] = s_
                    for r in range(3):
                        s_ = 0.0
                        for m in range(6):
                            s_ += X[k, m, r, b] * A[p, m, b]
                        A[k, r, b] = s_
                    for r in range(3, 6):
                        s_ = 0.0
                        for m in range(3, 6):
                            s_ += X[k, m, r, b] * A[p, m, b]
                        A[k, r, b] = s_
                else:
                    for r in range(6):
                        V[k, r, b] = 0.0
                    for r in range(3):
                        s_ = 0.0
                        for m in range(6):
                            s_ += X[k, m, r, b] * a0[m, b]
                        A[k, r, b] = s_
                    for r in range(3, 6):
                        s_ = 0.0
                        for m in range(3, 6):
                            s_ += X[k, m, r, b] * a0[m, b]
                        A[k, r, b] = s_
                V[k, ek, b] += qd[t, k, b]
                A[k, ek, b] += 0.0
                # v x (S qd): S the unit vector e_ek, so (ml, mw) are its entries
                scale = qd[t, k, b]
                vl0, vl1, vl2, w0, w1, w2 = V[k, 0, b], V[k, 1, b], V[k, 2, b], V[k, 3, b], V[k, 4, b], V[k, 5, b]
                ml0 = 1.0 if ek == 0 else 0.0
                ml1 = 1.0 if ek == 1 else 0.0
                ml2 = 1.0 if ek == 2 else 0.0
                mw0 = 1.0 if ek == 3 else 0.0
                mw1 = 1.0 if ek == 4 else 0.0
                mw2 = 1.0 if ek == 5 else 0.0
                A[k, 0, b] += scale * (w1 * ml2 - w2 * ml1 + vl1 * mw2 - vl2 * mw1)
                A[k, 1, b] += scale * (w2 * ml0 - w0 * ml2 + vl2 * mw0 - vl0 * mw2)
                A[k, 2, b] += scale * (w0 * ml1 - w1 * ml0 + vl0 * mw1 - vl1 * mw0)
                A[k, 3, b] += scale * (w1 * mw2 - w2 * mw1)
                A[k, 4, b] += scale * (w2 * mw0 - w0 * mw2)
                A[k, 5, b] += scale * (w0 * mw1 - w1 * mw0)
                h0 = I[k, 0, 0, b] * vl0 + I[k, 0, 1, b] * vl1 + I[k, 0, 2, b] * vl2 + I[k, 0, 3, b] * w0 + I[k, 0, 4, b] * w1 + I[k, 0, 5, b] * w2
                h1 = I[k, 1, 0, b] * vl0 + I[k, 1, 1, b] * vl1 + I[k, 1, 2, b] * vl2 + I[k, 1, 3, b] * w0 + I[k, 1, 4, b] * w1 + I[k, 1, 5, b] * w2
                h2 = I[k, 2, 0, b] * vl0 + I[k, 2, 1, b] * vl1 + I[k, 2, 2, b] * vl2 + I[k, 2, 3, b] * w0 + I[k, 2, 4, b] * w1 + I[k, 2, 5, b] * w2
                h3 = I[k, 3, 0, b] * vl0 + I[k, 3, 1, b] * vl1 + I[k, 3, 2, b] * vl2 + I[k, 3, 3, b] * w0 + I[k, 3, 4, b] * w1 + I[k, 3, 5, b] * w2
                h4 = I[k, 4, 0, b] * vl0 + I[k, 4, 1, b] * vl1 + I[k, 4, 2, b] * vl2 + I[k, 4, 3, b] * w0 + I[k, 4, 4, b] * w1 + I[k, 4, 5, b] * w2
                h5 = I[k, 5, 0, b] * vl0 + I[k, 5, 1, b] * vl1 + I[k, 5, 2, b] * vl2 + I[k, 5, 3, b] * w0 + I[k, 5, 4, b] * w1 + I[k, 5, 5, b] * w2
                F[k, 0, b] = w1 * h2 - w2 * h1
                F[k, 1, b] = w2 * h0 - w0 * h2
                F[k, 2, b] = w0 * h1 - w1 * h0
                F[k, 3, b] = w1 * h5 - w2 * h4 + vl1 * h2 - vl2 * h1
                F[k, 4, b] = w2 * h3 - w0 * h5 + vl2 * h0 - vl0 * h2
                F[k, 5, b] = w0 * h4 - w1 * h3 + vl0 * h1 - vl1 * h0
                for r in range(6):
                    s_ = 0.0
                    for m in range(6):
                        s_ += I[k, r, m, b] * A[k, m, b]
                    F[k, r, b] += s_
        for k in range(nb - 1, -1, -1):
            p = parent[k]
            for b in range(B):
                nle[t, k, b] = F[k, e[k], b]
            if p >= 0:
                _add_force_to_parent_runs(X, k, F, p, acc)


@njit
def _add_force_to_parent_runs(X, k, f, p, acc):
    """rbd._add_force_to_parent, ``f[p] += X[k] f[k]``, the runs innermost."""
    B = acc.shape[0]
    for r in range(3):
        for b in range(B):
            acc[b] = 0.0
        for m in range(3):
            for b in range(B):
                acc[b] += X[k, r, m, b] * f[k, m, b]
        for b in range(B):
            f[p, r, b] += acc[b]
    for r in range(3, 6):
        for b in range(B):
            acc[b] = 0.0
        for m in range(6):
            for b in range(B):
                acc[b] += X[k, r, m, b] * f[k, m, b]
        for b in range(B):
            f[p, r, b] += acc[b]


@njit
def _rigid_engine(ch, wk, q, qd, M, nle):
    """rbd.crba and rbd.nonlinear_effects as the engine calls them, one run, every tick."""
    for t in range(q.shape[0]):
        rbd.crba(ch, wk, q[t], wk.zero, M[t])
        rbd.nonlinear_effects(ch, wk, q[t], qd[t], nle[t])


def rigid_ceiling(B, ticks, repeat):
    """``(engine s, runs innermost s, median ratio, bitwise equal)``: rbd's CRBA and RNEA of
    ``ticks`` recorded ticks of ``B`` paper-preset runs, one run at a time as the engine calls
    them against all runs in one call with the runs innermost, CPU time, interleaved rounds."""
    seconds = (ticks + 1) * DT
    chains, qs, qds, works = [], [], [], []
    for s in range(B):
        p, c, ref = build("adrc", "paper", seed=s)
        res = simulate(p, c, ref, duration=seconds)
        ch = p.model.chain
        chains.append(ch)
        works.append(p.state.work)
        qs.append(np.ascontiguousarray(res["q"][:ticks]))
        qds.append(np.ascontiguousarray(res["qd"][:ticks]))
    ch0 = chains[0]
    assert all((ch.kind == rbd.REVOLUTE).all() and (ch.unit_axis >= 0).all() for ch in chains)
    assert all(np.array_equal(ch.parent, ch0.parent) and np.array_equal(ch.unit_axis, ch0.unit_axis)
               for ch in chains)
    nb = ch0.parent.shape[0]
    Me, nle_e = [np.zeros((ticks, nb, nb)) for _ in range(B)], [np.zeros((ticks, nb)) for _ in range(B)]
    args_e = [(chains[b], works[b], qs[b], qds[b], Me[b], nle_e[b]) for b in range(B)]
    soa = lambda xs: np.ascontiguousarray(np.stack(xs, axis=-1))
    M_i, nle_i = np.zeros((ticks, nb, nb, B)), np.zeros((ticks, nb, B))
    z = np.zeros
    args_i = (ch0.parent, ch0.unit_axis, soa([ch.axis for ch in chains]), soa([ch.R0 for ch in chains]),
              soa([ch.p0 for ch in chains]), soa([ch.I for ch in chains]), soa([ch.a0 for ch in chains]),
              soa(qs), soa(qds), z((nb, 6, 6, B)), z((nb, 3, B)), z((nb, 6, B)), z((nb, 6, B)), z((nb, 6, B)),
              z((nb, 6, 6, B)), z((nb, 6, B)), z((6, 6, B)), z(B), M_i, nle_i)
    time_e = lambda: sum(cpu(_rigid_engine, *a) for a in args_e)
    time_i = lambda: cpu(_rigid_runs_inner, *args_i)
    time_e(), time_i()
    equal = all(np.array_equal(Me[b], M_i[..., b]) and np.array_equal(nle_e[b], nle_i[..., b]) for b in range(B))
    te, ti = [], []
    for _ in range(repeat):
        te.append(time_e())
        ti.append(time_i())
    return med(te), med(ti), med(a / b for a, b in zip(te, ti)), equal


def amdahl(prof, r_sub, r_rig):
    """Print what a batch could gain on a whole tick (Amdahl's law) with the substeps ``r_sub``
    times faster, and with the rigid-body terms ``r_rig`` times faster as well (the friction's
    linearisation, exp and tanh, as today), the rest as today; and with those parts at no cost.
    Each on two bases: the parts' shares of the whole tick (the remainder not vectorised), and of
    the parts measured alone (the remainder spread over them in proportion: the largest share a
    vectorised part can have)."""
    print(f"Amdahl's law on a whole tick: a batch's speed-up with the substeps at {r_sub:.2f}x, the "
          f"rigid-body terms at {r_rig:.2f}x (the ratios measured above at the largest B), or those at no cost")
    print("(the substeps' ratio is the frozen scheme's; the rigid preset's multirate substeps evaluate the "
          "friction's exp and tanh in every substep, which numba without SVML does not vectorise)")
    print(f"{'plant':6s} {'vectorised':36s} {'share':>7s} {'measured':>9s} {'no cost':>8s}")
    for pl in PLANTS:
        t = med(prof[pl, "tick"])
        alone = t - med(prof[pl, "rest"])
        sub = med(prof[pl, "substeps"])
        rig = med(prof[pl, "crba+rnea"])
        for basis, tot in (("tick", t), ("parts", alone)):
            for name, parts in (("substeps", ((sub, r_sub),)),
                                ("substeps + CRBA/RNEA", ((sub, r_sub), (rig, r_rig)))):
                f = sum(x for x, _ in parts) / tot
                after = 1.0 - f + sum(x / r for x, r in parts) / tot
                print(f"{pl:6s} {name + ' (of the ' + basis + ')':36s} {f:7.1%} {1 / after:8.2f}x "
                      f"{1 / (1 - f):7.2f}x")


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
        print("(rest: the tick less its parts measured alone -- the hold, the probes, the loop, the per-tick "
              "Python work of a run (its noise and load tables, its result's arrays) and what the parts cost "
              "more together than alone; a run's fixed set-up outside its ticks, CPU ms: "
              + ", ".join(f"{pl} {med(prof[pl, 'set-up']) * 1e3:.1f}" for pl in PLANTS) + ")")
    if "ceiling" not in skip:
        print(f"the ceiling across runs, the frozen scheme's substeps of {args.ceiling_ticks} recorded ticks "
              f"per run (paper preset), CPU us per run-tick; ratio = median of each round's")
        print(f"{'B':>3s} {'runs outermost':>15s} {'runs innermost':>15s} {'ratio':>6s} {'bitwise':>8s}")
        ratios = {}
        for B in sizes:
            if B < 2:
                continue
            to, ti, ratios[B], equal, _ = simd_ceiling(B, args.ceiling_ticks, args.repeat)
            rt = B * args.ceiling_ticks
            print(f"{B:3d} {to / rt * 1e6:15.2f} {ti / rt * 1e6:15.2f} {ratios[B]:6.2f} {equal!s:>8s}")
        packed, scalar = vector_instructions(_frozen_substeps)
        print(f"(its compiled code: {packed} packed 4-wide double instructions, {scalar} scalar ones)")
        print(f"the ceiling across runs, rbd.crba + rbd.nonlinear_effects of {args.ceiling_ticks} recorded ticks "
              f"per run (paper preset), CPU us per run-tick: as the engine calls them, one run at a time, "
              f"against the runs innermost")
        print(f"{'B':>3s} {'engine':>15s} {'runs innermost':>15s} {'ratio':>6s} {'bitwise':>8s}")
        rig = {}
        for B in sizes:
            if B < 2:
                continue
            te, ti, rig[B], equal = rigid_ceiling(B, args.ceiling_ticks, args.repeat)
            rt = B * args.ceiling_ticks
            print(f"{B:3d} {te / rt * 1e6:15.2f} {ti / rt * 1e6:15.2f} {rig[B]:6.2f} {equal!s:>8s}")
        packed, scalar = vector_instructions(_rigid_runs_inner)
        print(f"(its compiled code: {packed} packed 4-wide double instructions, {scalar} scalar ones)")
        if prof and ratios:
            amdahl(prof, ratios[max(ratios)], rig[max(rig)])

if __name__ == "__main__":
    main()
