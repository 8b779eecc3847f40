"""Closed-loop simulation cost: both engines, every controller, both plant presets (one run).

For each controller of the paper's experiments on the ``paper`` and ``rigid`` plant presets and
for both engines, prints: the real-time factor (simulated s per wall s, one core; and per CPU s
of this process, which a busy shared machine does not inflate), us per tick, and the tick's cost
against references measured in the same round on the run's own states, samples and commands:

- ``tick/dyn``: the compiled rigid-body dynamics the preset's scheme evaluates per tick, replayed
  at the recorded states (``"frozen"``: one CRBA and one RNEA a tick; ``"multirate"``: one CRBA,
  one RNEA per bias refresh (each half tick on an elastic arm, once a tick on a rigid one) and a
  Cholesky factorisation and solve per substep; ``"aba"``: one ``rbd.aba`` per substep);
- ``tick/step``: the plant's whole integration of a tick (``kernels.step`` replayed alone: the
  dynamics plus friction, gear and current-loop terms);
- ``tasks``: the controller's compiled tasks replayed alone on the run's recorded encoder
  samples (CPU per tick, and its share of the tick); a second table gives each task's cost per
  call, run alone at its period.

The ADRC also runs on each plant with the old default scheme (``"aba"`` at 5 substeps, set by
``plant.integrator`` / ``plant.substeps``) in the same rounds; ``vs aba:5`` is the median of
each round's ratio of the two real-time factors (CPU).

Then the compile time: a fresh process with an empty numba cache runs one compiled run and one
batch (what a new machine or an edited source pays once), and a second process on that cache
(what every later process pays). Last, the batch throughput (simulated s per wall s per core) of
one compiled call at batch sizes 1, 8 and 64 on both plants. Timings are interleaved over
``--repeat`` rounds (the references in every round, beside the runs); medians are printed.

Run: ``python benchmarks/bench_sim.py [--seconds 1] [--python-seconds 0.2] [--batch-seconds 0.25]
[--no-cold]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from numba import njit

from adrcarm.experiments.experiment import CONTROLLERS, PLANTS, Experiment
from adrcarm.plant import kernels
from adrcarm.robot import rbd
from adrcarm.scenario.run import build_run
from adrcarm.sim import SimOptions, simulate, simulate_batch
from adrcarm.sim.engine import no_task
from adrcarm.sim.simulator import plant_kernels

DT = 2e-4
#: the scheme the presets used before the convergence rule chose theirs: ABA at 5 substeps
OLD_DEFAULT = ("aba", 5)


def build(controller, plant, seed=0, scheme=None):
    """``(plant, controller, reference)`` of the experiment; ``scheme`` = ``(integrator,
    substeps)`` overrides the preset's (``plant.integrator``, ``plant.substeps``)."""
    spec = Experiment(controller=controller, plant=plant, seed=seed, w=2.0).spec()
    if scheme is not None:
        spec = dataclasses.replace(spec, plant=dataclasses.replace(
            spec.plant, integrator=scheme[0], substeps=scheme[1]))
    p, c, ref, _ = build_run(spec)
    return p, c, ref


@njit
def _replay_steps(step, model, state, i_cmd, load, noise, dt):
    for k in range(i_cmd.shape[0]):
        step(model, state, i_cmd[k], load[k], noise[k], dt)


def dynamics_cost(plant_kind, res, N):
    """CPU time per tick of the plant's compiled step alone, on the run's own commands."""
    p, _, ref = build("adrc", plant_kind)
    p.reset(ref.q[0])
    K = plant_kernels(p)
    i_cmd = np.ascontiguousarray(res["i_cmd"][:N])
    load = np.zeros_like(i_cmd)
    _, noise = p.draw_noise(len(i_cmd))
    noise = np.ascontiguousarray(noise)
    _replay_steps(K.step, p.model, p.state, i_cmd[:2], load[:2], noise[:2], DT)  # compile
    p.reset(ref.q[0])
    t = time.process_time()
    _replay_steps(K.step, p.model, p.state, i_cmd, load, noise, DT)
    return (time.process_time() - t) / len(i_cmd)


@njit
def _replay_dynamics(ch, wk, scheme, nsub, every, q, qd, tau, arm, acc, M, L, nle):
    """The rigid-body calls a tick of ``scheme`` makes (:func:`adrcarm.plant.kernels.step`), at
    each recorded state."""
    for k in range(q.shape[0]):
        if scheme == kernels.SCHEME_ABA:
            for _ in range(nsub):
                rbd.aba(ch, wk, q[k], qd[k], tau[k], arm, acc)
        else:
            rbd.crba(ch, wk, q[k], wk.zero, M)
            if scheme == kernels.SCHEME_FROZEN:
                rbd.nonlinear_effects(ch, wk, q[k], qd[k], nle)
            else:
                for sub in range(nsub):
                    if sub % every == 0:
                        rbd.nonlinear_effects(ch, wk, q[k], qd[k], nle)
                    kernels._factor(M, arm, L)
                    kernels._substitute(L, tau[k], nle, acc)


SCHEMES = {kernels.SCHEME_ABA: "aba", kernels.SCHEME_MULTIRATE: "multirate", kernels.SCHEME_FROZEN: "frozen"}


def dyn_cost(plant_kind, res, N):
    """``(CPU s per tick of the rigid-body dynamics the preset's scheme evaluates, its name)``,
    at the run's recorded joint states."""
    p, _, ref = build("adrc", plant_kind)
    p.reset(ref.q[0])
    m = p.model
    nsub = int(plant_kernels(p).substeps_for(m, DT))
    every = int(kernels.bias_every(m, nsub))
    q = np.ascontiguousarray(res["q"][:N])
    qd = np.ascontiguousarray(res["qd"][:N])
    tau = np.ascontiguousarray(np.zeros_like(q) + 1.0)
    n = q.shape[1]
    arm, acc, nle = np.full(n, 0.1), np.zeros(n), np.zeros(n)
    M, L = np.zeros((n, n)), np.zeros((n, n))
    ch, wk = m.chain, p.state.work
    args = (ch, wk, int(m.scheme), nsub, every)
    _replay_dynamics(*args, q[:2], qd[:2], tau[:2], arm, acc, M, L, nle)  # compile
    t = time.process_time()
    _replay_dynamics(*args, q, qd, tau, arm, acc, M, L, nle)
    name = SCHEMES[int(m.scheme)] + f" {nsub}"
    return (time.process_time() - t) / len(q), name


@njit
def _replay_tasks(f0, m0, f1, m1, f2, m2, params, state, Y):
    """The tasks due at each tick (``k % m == 0``, list order) on the samples ``Y``, as the
    engine's loop calls them."""
    for k in range(Y.shape[0]):
        y = Y[k]
        if m0 > 0 and k % m0 == 0:
            f0(params, state, k, y)
        if m1 > 0 and k % m1 == 0:
            f1(params, state, k, y)
        if m2 > 0 and k % m2 == 0:
            f2(params, state, k, y)


def task_cost(controller, plant_kind, res, N):
    """``(CPU s per tick of all the tasks, {task: CPU s per call run alone})``: the controller's
    compiled tasks replayed on the run's recorded encoder samples (``y_motor``), from its reset
    (the feedforward is a table computed before the run: a task reads one row of it)."""
    _, c, _ = build(controller, plant_kind)
    cc = c.compiled()
    Y = np.ascontiguousarray(res["y_motor"][:N])
    y0 = np.ascontiguousarray(Y[0])
    periods = [int(round(period / DT)) for _, period, _ in cc.tasks]

    def run(only=None):
        slots = []
        for i in range(3):
            if i < len(cc.tasks) and (only is None or only == i):
                slots += [cc.tasks[i][2], periods[i]]
            else:
                slots += [no_task, 0]
        cc.reset(cc.params, cc.state, y0)
        _replay_tasks(*slots, cc.params, cc.state, Y[:2])          # compile (once per kind)
        best = np.inf
        for _ in range(3):             # the least of three: a replay is short beside a run
            cc.reset(cc.params, cc.state, y0)
            t = time.process_time()
            _replay_tasks(*slots, cc.params, cc.state, Y)
            best = min(best, time.process_time() - t)
        return best / len(Y)

    alone = {name: run(i) * periods[i] for i, (name, _, _) in enumerate(cc.tasks)}
    return run(), alone


COLD = """
import sys, time
t0 = time.perf_counter()
import adrcarm.sim, adrcarm.scenario
t1 = time.perf_counter()
sys.path.insert(0, {bench!r})
import bench_sim as B
t = time.perf_counter(); B.one_run("adrc", "paper", "compiled", 0.01); t2 = time.perf_counter() - t
t = time.perf_counter(); B.batch_run("adrc", "paper", 2, 0.01); t3 = time.perf_counter() - t
print(t1 - t0, t2, t3)
"""


def cold_start(cache_dir):
    """``(import s, first run s, first batch s)`` of a fresh process with ``cache_dir`` as the
    numba cache (ADRC, paper plant)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir)}
    code = COLD.format(bench=os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return tuple(float(x) for x in out.stdout.split()[-3:])


def one_run(controller, plant, engine, seconds, scheme=None):
    """``(wall, cpu, result)`` of one run (cpu: this process's CPU time, which a busy shared
    machine does not inflate); ``scheme`` as :func:`build`."""
    p, c, ref = build(controller, plant, scheme=scheme)
    t, tc = time.perf_counter(), time.process_time()
    res = simulate(p, c, ref, duration=seconds, options=SimOptions(), engine=engine)
    return time.perf_counter() - t, time.process_time() - tc, res


def batch_run(controller, plant, size, seconds):
    runs = [build(controller, plant, seed=s) for s in range(size)]
    t, tc = time.perf_counter(), time.process_time()
    out = simulate_batch([r[0] for r in runs], [r[1] for r in runs], [r[2] for r in runs],
                         duration=seconds)
    wall, cpu = time.perf_counter() - t, time.process_time() - tc
    assert all(not isinstance(r, Exception) for r in out)
    return size * seconds / wall, size * seconds / cpu


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="simulated s per compiled run")
    ap.add_argument("--python-seconds", type=float, default=0.2, help="simulated s per Python-engine run")
    ap.add_argument("--batch-seconds", type=float, default=0.25, help="simulated s per run of a batch")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved rounds (medians)")
    ap.add_argument("--controllers", default=",".join(CONTROLLERS))
    ap.add_argument("--batch-sizes", default="1,8,64")
    ap.add_argument("--no-cold", action="store_true", help="skip the compile-from-scratch processes (minutes)")
    args = ap.parse_args(argv)
    ctrls = args.controllers.split(",")
    sizes = [int(s) for s in args.batch_sizes.split(",")]
    secs = {"compiled": args.seconds, "python": args.python_seconds}
    old = ("adrc", "old")             # the ADRC on the old default scheme (compiled engine only)
    first, times, cpus, results = {}, {}, {}, {}
    # first calls (compile; the order matters: the first one also compiles the plant kernels)
    for plant in PLANTS:
        for ctrl in ctrls:
            for engine in ("compiled", "python"):
                wall, _, res = one_run(ctrl, plant, engine, 0.01)
                first[ctrl, plant, engine] = wall
        first[old + (plant,)] = one_run("adrc", plant, "compiled", 0.01, OLD_DEFAULT)[0]
    # interleaved rounds: each round measures the references next to the runs, so a ratio
    # compares costs measured within seconds of each other (a shared machine drifts)
    N = int(args.seconds / DT)
    ratio_dyn, ratio_step, ratio_old, share = {}, {}, {}, {}
    dyn_us, step_us, task_us, alone_ns, scheme = {}, {}, {}, {}, {}
    for _ in range(args.repeat):
        for plant in PLANTS:
            for ctrl in ctrls:
                for engine in ("compiled", "python"):
                    wall, cpu, res = one_run(ctrl, plant, engine, secs[engine])
                    times.setdefault((ctrl, plant, engine), []).append(wall)
                    cpus.setdefault((ctrl, plant, engine), []).append(cpu)
                    results[ctrl, plant, engine] = res
            wall, cpu, _ = one_run("adrc", plant, "compiled", args.seconds, OLD_DEFAULT)
            times.setdefault(old + (plant,), []).append(wall)
            cpus.setdefault(old + (plant,), []).append(cpu)
            ref = results[ctrls[0], plant, "compiled"]
            d, scheme[plant] = dyn_cost(plant, ref, N)
            st = dynamics_cost(plant, ref, N)
            dyn_us.setdefault(plant, []).append(d * 1e6)
            step_us.setdefault(plant, []).append(st * 1e6)
            for ctrl in ctrls:
                tk, alone = task_cost(ctrl, plant, results[ctrl, plant, "compiled"], N)
                task_us.setdefault((ctrl, plant), []).append(tk * 1e6)
                for name, x in alone.items():
                    alone_ns.setdefault((ctrl, plant, name), []).append(x * 1e9)
                tick = cpus[ctrl, plant, "compiled"][-1] / (args.seconds / DT + 1)
                share.setdefault((ctrl, plant), []).append(tk / tick)
                for engine in ("compiled", "python"):
                    tick = cpus[ctrl, plant, engine][-1] / (secs[engine] / DT + 1)
                    ratio_dyn.setdefault((ctrl, plant, engine), []).append(tick / d)
                    ratio_step.setdefault((ctrl, plant, engine), []).append(tick / st)
            if "adrc" in ctrls:
                ratio_old.setdefault(plant, []).append(cpus[old + (plant,)][-1]
                                                       / cpus["adrc", plant, "compiled"][-1])
            tick = cpus[old + (plant,)][-1] / (args.seconds / DT + 1)
            ratio_step.setdefault(old + (plant,), []).append(tick / st)
    med = statistics.median
    print("compiled dynamics the preset's scheme evaluates (CPU per tick): "
          + ", ".join(f"{p} {med(dyn_us[p]):.2f} us ({scheme[p]})" for p in PLANTS))
    print("compiled plant step alone (kernels.step, CPU per tick): "
          + ", ".join(f"{p} {med(step_us[p]):.2f} us" for p in PLANTS))
    print("(tick/dyn, tick/step, tasks share: medians of each round's ratio, both measured in that round)")
    print(f"{'controller':10s} {'plant':6s} {'engine':9s} {'RTF':>8s} {'RTF cpu':>8s} {'us/tick':>9s} "
          f"{'tick/dyn':>9s} {'tick/step':>10s} {'tasks us':>9s} {'share':>6s} {'first call s':>13s}")
    for plant in PLANTS:
        for ctrl in ctrls:
            for engine in ("compiled", "python"):
                wall = med(times[ctrl, plant, engine])
                cpu = med(cpus[ctrl, plant, engine])
                ticks = secs[engine] / DT + 1
                us = wall / ticks * 1e6
                tasks = (f"{med(task_us[ctrl, plant]):9.2f} {med(share[ctrl, plant]):6.2f}"
                         if engine == "compiled" else f"{'':9s} {'':6s}")
                print(f"{ctrl:10s} {plant:6s} {engine:9s} {secs[engine] / wall:8.1f} "
                      f"{secs[engine] / cpu:8.1f} {us:9.2f} "
                      f"{med(ratio_dyn[ctrl, plant, engine]):9.2f} {med(ratio_step[ctrl, plant, engine]):10.2f} "
                      f"{tasks} {first[ctrl, plant, engine]:13.2f}")
        wall, cpu = med(times[old + (plant,)]), med(cpus[old + (plant,)])
        label = f"{OLD_DEFAULT[0]}:{OLD_DEFAULT[1]}"
        print(f"{'adrc':10s} {plant:6s} {label:9s} {args.seconds / wall:8.1f} {args.seconds / cpu:8.1f} "
              f"{wall / (args.seconds / DT + 1) * 1e6:9.2f} {'':9s} {med(ratio_step[old + (plant,)]):10.2f} "
              f"{'':9s} {'':6s} {first[old + (plant,)]:13.2f}")
    if ratio_old:
        print(f"ADRC, preset scheme vs the old default {OLD_DEFAULT[0]}:{OLD_DEFAULT[1]} "
              "(RTF cpu ratio, median of the rounds): "
              + ", ".join(f"{p} {med(ratio_old[p]):.2f}x ({scheme[p]})" for p in PLANTS))
    print("controller tasks replayed alone on the run's samples, CPU ns per call (each task alone at "
          "its period; the position task's calls include the tick's TD when it runs first):")
    for plant in PLANTS:
        for ctrl in ctrls:
            cells = [f"{name} {med(v):7.0f}" for (c, p_, name), v in alone_ns.items()
                     if c == ctrl and p_ == plant]
            print(f"  {ctrl:10s} {plant:6s} all {1e3 * med(task_us[ctrl, plant]):7.0f} per tick; "
                  + "; ".join(cells))
    print("(first call: in this process, after the first combination has loaded or compiled the "
          "shared kernels)")
    if not args.no_cold:
        with tempfile.TemporaryDirectory() as cache:
            imp, run1, batch1 = cold_start(cache)
            imp2, run2, batch2 = cold_start(cache)
        print(f"compile, ADRC on the paper plant: empty numba cache: import {imp:.1f} s, first run "
              f"{run1:.1f} s, first batch {batch1:.1f} s; next process on that cache: import {imp2:.1f} s, "
              f"first run {run2:.2f} s, first batch {batch2:.2f} s")
    print(f"batch throughput, one compiled call ({args.batch_seconds:g} s per run), "
          f"simulated s per wall s per core:")
    tput = {}
    for plant in PLANTS:
        for ctrl in ctrls:
            batch_run(ctrl, plant, 1, 0.01)   # compile (or load) the batch loop of this structure
    for _ in range(args.repeat):
        for plant in PLANTS:
            for ctrl in ctrls:
                for b in sizes:
                    tput.setdefault((ctrl, plant, b), []).append(batch_run(ctrl, plant, b, args.batch_seconds))
    print(f"{'controller':10s} {'plant':6s} " + " ".join(f"{'B=' + str(b):>9s} {'(cpu)':>7s}" for b in sizes))
    for plant in PLANTS:
        for ctrl in ctrls:
            cells = []
            for b in sizes:
                w = statistics.median(x[0] for x in tput[ctrl, plant, b])
                c = statistics.median(x[1] for x in tput[ctrl, plant, b])
                cells.append(f"{w:9.1f} {c:7.1f}")
            print(f"{ctrl:10s} {plant:6s} " + " ".join(cells))


if __name__ == "__main__":
    main()
