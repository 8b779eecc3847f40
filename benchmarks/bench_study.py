"""Runs per second of a study in this process and on a LocalCluster of one and two workers, and the
study engine's overhead per run against the bare simulations (ratios measured in one run).

The study is the shipped ``robustness-mc`` (random payload, model error, friction, gear stiffness,
encoder noise, torque pulse; four controllers on common samples), cut to ``--duration`` s of the
circle and ``--samples`` samples. Each measurement draws fresh samples (another Sobol' seed), so
no run finds its feedforward table cached from an earlier one; the reference path and the
compiled kernels are warm everywhere. The rounds interleave the four ways of running and the
medians are reported:

* ``bare``: ``execute_run`` on each RunSpec in a loop, nothing else (the simulation time), the
  runs one by one;
* ``batched``: the same runs through the worker's ``run_batch`` (built one by one, simulated in one
  ``simulate_batch`` call per controller kind, measured one by one), rows only;
* ``serial``: ``run_study(workers=0)``: batches, rows, Parquet parts, in one process;
* ``cluster-1`` / ``cluster-2``: the same on a LocalCluster of one / two single-threaded workers
  (started once, warmed up, then reused), so the overhead of scheduling and moving rows shows.

``bare`` and ``batched`` are also measured on the worker of the one-worker LocalCluster
(``bare@worker``, ``batched@worker``: a Dask worker's memory allocator returns freed memory to the
system at once, MALLOC_TRIM_THRESHOLD_, so the two ways touch fresh memory differently there).
Within a round, ``bare`` and ``batched`` run the same samples (the caches of the runs' models and
feedforward tables emptied before each), so their ratio is paired: the samples' costs differ by
more than the two ways do (the gear stiffness sets the plant's substeps).

Run: ``python benchmarks/bench_study.py [--samples 4] [--duration 0] [--rounds 3]`` (duration 0:
the whole 3.9 s circle). For the whole circle the last line estimates the wall time of the full ``adrcarm study robustness-mc`` (1,000 samples x
4 controllers of the 3.9 s circle) on two workers from the measured two-worker rate.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from adrcarm.scenario import execute_run  # noqa: E402
from adrcarm.study import run_study  # noqa: E402
from adrcarm.study.executors import DaskExecutor  # noqa: E402
from adrcarm.study.worker import run_batch  # noqa: E402
from adrcarm._infra.toml import read_toml  # noqa: E402
from adrcarm.study.spec import parse_study, shipped_studies  # noqa: E402


def make_study(samples: int, duration: float | None, seed: int):
    path = shipped_studies()["robustness-mc"]
    d = read_toml(path)
    d["samples"], d["seed"], d["worst"] = samples, seed, 0
    if duration is not None:
        d.setdefault("set", {})["duration"] = duration
        lo, hi = 0.3 * duration, 0.8 * duration  # the pulse still falls inside the run
        d["factors"]["plant.loads.0.t0"] = {"dist": "uniform", "low": lo, "high": hi}
    return parse_study(d, str(path))


def _local(how: str, samples: int, duration, seed: int, out: str) -> tuple[float, float]:
    """One ``bare``, ``batched`` or ``serial`` measurement (wall s, CPU s), in the process that
    calls it (the helper process, or a cluster's worker)."""
    from adrcarm.scenario import run as R

    study = make_study(samples, duration, seed)
    for cache in (R.feedforward_table, R._true_robot, R.nominal_robot):   # as for fresh samples
        cache.cache_clear()
    t0, c0 = time.perf_counter(), time.process_time()
    if how == "bare":
        for r in study.runs:
            execute_run(r.spec, key=r.key)
    elif how == "batched":
        rows = run_batch([r.spec for r in study.runs], [r.key for r in study.runs])
        assert not [r for r in rows if r["status"] == "failed"], rows
    else:
        res = run_study(study, out, workers=0, progress=False)
        assert res.done == len(study.runs) and not res.failed
    return time.perf_counter() - t0, time.process_time() - c0


def main(argv=None):
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=4, help="samples per measurement (x 4 controllers)")
    ap.add_argument("--duration", type=float, default=0.0, help="simulated seconds of the circle (0: all 3.9 s)")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    duration = args.duration or None
    tmp = tempfile.mkdtemp(prefix="bench_study_")
    seeds = iter(range(10_000, 20_000))
    times = {k: [] for k in ("bare", "batched", "serial", "cluster-1", "cluster-2", "bare@worker",
                             "batched@worker")}
    # CPU seconds: the measuring process plus, on a cluster, its workers; a busy machine inflates
    # wall times, much less the CPU a job uses
    cpu = {k: [] for k in times}
    n_runs = len(make_study(args.samples, duration, 0).runs)
    # bare and serial run in a helper process of their own: the LocalClusters' schedulers live in
    # this one (as in `adrcarm study`) and their event loops would take CPU and the GIL from them
    helper = ProcessPoolExecutor(1, mp_context=mp.get_context("spawn"))
    try:
        # warm-up: compiled kernels, the robot, the reference path, in the helper and in the workers
        for how in ("serial", "bare"):
            helper.submit(_local, how, 1, duration, next(seeds), os.path.join(tmp, "warm0" + how)).result()
        clusters = {}
        for n in (1, 2):
            ex = DaskExecutor(workers=n)
            run_study(make_study(2 * n, duration, next(seeds)), os.path.join(tmp, f"warm{n}"), progress=False,
                      executor=ex)
            clusters[f"cluster-{n}"] = ex
        clusters["cluster-1"].client.submit(_local, "bare", 1, duration, next(seeds), os.path.join(tmp, "warm-w"),
                                            pure=False).result()
        for rnd in range(args.rounds):
            pair = {"": next(seeds), "@worker": next(seeds)}    # bare and batched: the same samples
            for how in times:
                out = os.path.join(tmp, f"{how}-{rnd}")
                if how in ("bare", "batched", "serial"):
                    seed = pair[""] if how != "serial" else next(seeds)
                    wall, c = helper.submit(_local, how, args.samples, duration, seed, out).result()
                elif how.endswith("@worker"):
                    wall, c = clusters["cluster-1"].client.submit(
                        _local, how.split("@")[0], args.samples, duration, pair["@worker"], out, pure=False).result()
                else:
                    study = make_study(args.samples, duration, next(seeds))
                    t0, c0, w0 = time.perf_counter(), time.process_time(), _worker_cpu(clusters[how])
                    res = run_study(study, out, progress=False, executor=clusters[how])
                    assert res.done == n_runs and not res.failed
                    wall = time.perf_counter() - t0
                    c = time.process_time() - c0 + _worker_cpu(clusters[how]) - w0
                times[how].append(wall)
                cpu[how].append(c)
        for ex in clusters.values():
            ex.close()
    finally:
        helper.shutdown()
        shutil.rmtree(tmp, ignore_errors=True)

    med = {k: statistics.median(v) for k, v in times.items()}
    mcpu = {k: statistics.median(v) for k, v in cpu.items()}
    sim_s = duration or 3.8916
    print(f"robustness-mc cut to {sim_s:g} s of the circle: {args.samples} samples x 4 controllers = {n_runs} runs "
          f"per measurement, {args.rounds} interleaved rounds, medians; {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.1f}")
    print(f"{'how':14s} {'wall [s]':>9s} {'runs/s':>8s} {'wall vs bare':>13s} {'CPU s/run':>10s} {'CPU vs bare':>12s}")
    for k, t in med.items():
        print(f"{k:14s} {t:9.2f} {n_runs / t:8.2f} {t / med['bare']:13.3f} {mcpu[k] / n_runs:10.3f} "
              f"{mcpu[k] / mcpu['bare']:12.3f}")
    for k in ("serial", "cluster-1", "cluster-2"):
        print(f"engine overhead per run against the bare simulations, {k}: CPU {100 * (mcpu[k] / mcpu['bare'] - 1):+.1f} %,"
              f" wall {100 * (med[k] / med['bare'] - 1):+.1f} % (target < 10 %)")
    for where, b, o in (("this process", "batched", "bare"), ("a Dask worker", "batched@worker", "bare@worker")):
        rc = [x / y for x, y in zip(cpu[b], cpu[o])]
        rw = [x / y for x, y in zip(times[b], times[o])]
        print(f"batched against one by one, in {where} (the same runs; median of the rounds' ratios): CPU per run "
              f"x{statistics.median(rc):.3f} ({min(rc):.3f}-{max(rc):.3f}), wall x{statistics.median(rw):.3f}")
    print(f"two workers against one (wall): x{med['cluster-1'] / med['cluster-2']:.2f}")
    if duration is None:
        cpu_run = mcpu["cluster-2"] / n_runs
        print(f"estimate for adrcarm study robustness-mc (4,000 runs of the 3.9 s circle) on two idle cores: "
              f"{4000 * cpu_run / 2 / 60:.0f} min ({cpu_run:.3f} CPU s per run on the two-worker cluster; "
              f"measured here at the machine's load: {4000 * med['cluster-2'] / n_runs / 60:.0f} min)")


def _worker_cpu(ex) -> float:
    """CPU seconds the cluster's worker processes have used so far."""
    if ex is None:
        return 0.0
    return float(sum(ex.client.run(time.process_time).values()))

if __name__ == "__main__":
    main()
