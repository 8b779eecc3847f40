"""Closed-loop simulation cost: both engines, every controller, both plant presets (one run).

For each controller of the paper's experiments on the ``paper`` and ``rigid`` plant presets and
for both engines, prints: the real-time factor (simulated s per wall s, one core; and per CPU s
of this process, which a busy shared machine does not inflate), us per tick, and the tick's cost
against two references measured in the same run on the run's own states and commands:

- ``tick/dyn``: the compiled rigid-body dynamics calls a tick makes (``rbd.aba`` once per
  substep for the default scheme, at the recorded states), the floor the issue's target names;
- ``tick/step``: the plant's whole integration of a tick (``kernels.step`` replayed alone:
  the dynamics plus friction, gear and current-loop terms).

Then the compile time: a fresh process with an empty numba cache runs one compiled run and one
batch (what a new machine or an edited source pays once), and a second process on that cache
(what every later process pays). Last, the batch throughput (simulated s per wall s per core) of
one compiled call at batch sizes 1, 8 and 64 on both plants. Timings are interleaved over
``--repeat`` rounds (the dynamics references in every round, beside the runs); medians are printed.

Run: ``python benchmarks/bench_sim.py [--seconds 1] [--python-seconds 0.2] [--batch-seconds 0.25]
[--no-cold]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from numba import njit

from adrcarm.experiments.experiment import CONTROLLERS, PLANTS, Experiment
from adrcarm.robot import rbd
from adrcarm.scenario.run import build_run
from adrcarm.sim import SimOptions, simulate, simulate_batch
from adrcarm.sim.simulator import plant_kernels

DT = 2e-4


def build(controller, plant, seed=0):
    p, c, ref, _ = build_run(Experiment(controller=controller, plant=plant, seed=seed, w=2.0).spec())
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
def _replay_aba(ch, wk, q, qd, tau, arm, acc, calls):
    for k in range(q.shape[0]):
        for _ in range(calls):
            rbd.aba(ch, wk, q[k], qd[k], tau[k], arm, acc)


def aba_cost(plant_kind, res, N):
    """``(CPU s per tick of the ABA calls a tick makes, calls per tick)``: one ``rbd.aba`` per
    substep (the default scheme), at the run's recorded joint states."""
    p, _, ref = build("adrc", plant_kind)
    p.reset(ref.q[0])
    calls = int(plant_kernels(p).substeps_for(p.model, DT))
    q = np.ascontiguousarray(res["q"][:N])
    qd = np.ascontiguousarray(res["qd"][:N])
    tau = np.ascontiguousarray(np.zeros_like(q) + 1.0)
    arm = np.full(q.shape[1], 0.1)
    acc = np.zeros(q.shape[1])
    ch, wk = p.model.chain, p.state.work
    _replay_aba(ch, wk, q[:2], qd[:2], tau[:2], arm, acc, calls)  # compile
    t = time.process_time()
    _replay_aba(ch, wk, q, qd, tau, arm, acc, calls)
    return (time.process_time() - t) / len(q), calls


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


def one_run(controller, plant, engine, seconds):
    """``(wall, cpu, result)`` of one run (cpu: this process's CPU time, which a busy shared
    machine does not inflate)."""
    p, c, ref = build(controller, plant)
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
    first, times, cpus, results = {}, {}, {}, {}
    # first calls (compile; the order matters: the first one also compiles the plant kernels)
    for plant in PLANTS:
        for ctrl in ctrls:
            for engine in ("compiled", "python"):
                wall, _, res = one_run(ctrl, plant, engine, 0.01)
                first[ctrl, plant, engine] = wall
    # interleaved rounds: each round measures the dynamics references next to the runs, so a
    # ratio compares costs measured within seconds of each other (a shared machine drifts)
    N = int(args.seconds / DT)
    ratio_dyn, ratio_step, dyn_us, step_us, calls = {}, {}, {}, {}, {}
    for _ in range(args.repeat):
        for plant in PLANTS:
            for ctrl in ctrls:
                for engine in ("compiled", "python"):
                    wall, cpu, res = one_run(ctrl, plant, engine, secs[engine])
                    times.setdefault((ctrl, plant, engine), []).append(wall)
                    cpus.setdefault((ctrl, plant, engine), []).append(cpu)
                    results[ctrl, plant, engine] = res
            ref = results[ctrls[0], plant, "compiled"]
            d, calls[plant] = aba_cost(plant, ref, N)
            st = dynamics_cost(plant, ref, N)
            dyn_us.setdefault(plant, []).append(d * 1e6)
            step_us.setdefault(plant, []).append(st * 1e6)
            for ctrl in ctrls:
                for engine in ("compiled", "python"):
                    tick = cpus[ctrl, plant, engine][-1] / (secs[engine] / DT + 1)
                    ratio_dyn.setdefault((ctrl, plant, engine), []).append(tick / d)
                    ratio_step.setdefault((ctrl, plant, engine), []).append(tick / st)
    med = statistics.median
    print("compiled dynamics a tick makes (rbd.aba per substep, CPU per tick): "
          + ", ".join(f"{p} {med(dyn_us[p]):.2f} us ({calls[p]} calls)" for p in PLANTS))
    print("compiled plant step alone (kernels.step, CPU per tick): "
          + ", ".join(f"{p} {med(step_us[p]):.2f} us" for p in PLANTS))
    print("(tick/dyn, tick/step: medians of each round's ratio, both measured in that round)")
    print(f"{'controller':10s} {'plant':6s} {'engine':9s} {'RTF':>8s} {'RTF cpu':>8s} {'us/tick':>9s} "
          f"{'tick/dyn':>9s} {'tick/step':>10s} {'first call s':>13s}")
    for plant in PLANTS:
        for ctrl in ctrls:
            for engine in ("compiled", "python"):
                wall = med(times[ctrl, plant, engine])
                cpu = med(cpus[ctrl, plant, engine])
                ticks = secs[engine] / DT + 1
                us = wall / ticks * 1e6
                print(f"{ctrl:10s} {plant:6s} {engine:9s} {secs[engine] / wall:8.1f} "
                      f"{secs[engine] / cpu:8.1f} {us:9.2f} "
                      f"{med(ratio_dyn[ctrl, plant, engine]):9.2f} {med(ratio_step[ctrl, plant, engine]):10.2f} "
                      f"{first[ctrl, plant, engine]:13.2f}")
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
