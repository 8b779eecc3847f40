"""Closed-loop simulation cost: both engines, every controller, both plant presets (one run).

For each controller of the paper's experiments on the ``paper`` and ``rigid`` plant presets and
for both engines, prints: the real-time factor (simulated s per wall s, one core; and per CPU s
of this process, which a busy shared machine does not inflate), us per tick,
the tick's cost against the compiled dynamics it needs (``kernels.step``, the plant's whole
integration of a tick, replayed alone in a compiled loop on the run's own commands), and the
compile (first call) time in this process; then the batch throughput (simulated s per wall s per
core) of one compiled call at batch sizes 1, 8 and 64. Timings are interleaved over ``--repeat``
rounds; medians are printed.

Run: ``python benchmarks/bench_sim.py [--seconds 1] [--python-seconds 0.2] [--batch-seconds 0.25]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from numba import njit

from adrcarm.experiments.scenario import CONTROLLERS, PLANTS, Scenario
from adrcarm.scenario.run import build_run
from adrcarm.plant import Plant
from adrcarm.sim import SimOptions, simulate, simulate_batch
from adrcarm.sim.simulator import plant_kernels

DT = 2e-4


def build(controller, plant, seed=0):
    p, c, ref, _ = build_run(Scenario(controller=controller, plant=plant, seed=seed, w=2.0).spec())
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
    for _ in range(args.repeat):          # interleaved rounds
        for plant in PLANTS:
            for ctrl in ctrls:
                for engine in ("compiled", "python"):
                    wall, cpu, res = one_run(ctrl, plant, engine, secs[engine])
                    times.setdefault((ctrl, plant, engine), []).append(wall)
                    cpus.setdefault((ctrl, plant, engine), []).append(cpu)
                    results[ctrl, plant, engine] = res
    dyn = {plant: dynamics_cost(plant, results[ctrls[0], plant, "compiled"],
                                int(args.seconds / DT)) for plant in PLANTS}
    print(f"compiled dynamics (kernels.step alone, CPU per tick; tick/dyn below is CPU/CPU): "
          + ", ".join(f"{p} {dyn[p] * 1e6:.2f} us" for p in PLANTS))
    print(f"{'controller':10s} {'plant':6s} {'engine':9s} {'RTF':>8s} {'RTF cpu':>8s} {'us/tick':>9s} "
          f"{'tick/dyn':>9s} {'first call s':>13s}")
    for plant in PLANTS:
        for ctrl in ctrls:
            for engine in ("compiled", "python"):
                wall = statistics.median(times[ctrl, plant, engine])
                cpu = statistics.median(cpus[ctrl, plant, engine])
                ticks = secs[engine] / DT + 1
                us = wall / ticks * 1e6
                us_cpu = cpu / ticks * 1e6
                print(f"{ctrl:10s} {plant:6s} {engine:9s} {secs[engine] / wall:8.1f} "
                      f"{secs[engine] / cpu:8.1f} {us:9.2f} "
                      f"{us_cpu / (dyn[plant] * 1e6):9.2f} {first[ctrl, plant, engine]:13.2f}")
    print(f"batch throughput, one compiled call ({args.batch_seconds:g} s per run), "
          f"simulated s per wall s per core:")
    tput = {}
    for ctrl in ctrls:
        batch_run(ctrl, "paper", 1, 0.01)   # compile the batch loop of this structure
    for _ in range(args.repeat):
        for ctrl in ctrls:
            for b in sizes:
                tput.setdefault((ctrl, b), []).append(batch_run(ctrl, "paper", b, args.batch_seconds))
    print(f"{'controller':10s} " + " ".join(f"{'B=' + str(b):>9s} {'(cpu)':>7s}" for b in sizes))
    for ctrl in ctrls:
        cells = []
        for b in sizes:
            w = statistics.median(x[0] for x in tput[ctrl, b])
            c = statistics.median(x[1] for x in tput[ctrl, b])
            cells.append(f"{w:9.1f} {c:7.1f}")
        print(f"{ctrl:10s} " + " ".join(cells))


if __name__ == "__main__":
    main()
