"""Controller ticks against their period, the plant tick and Pinocchio's ABA (ratios, one run).

For the six-joint cascade ADRC (Table 2 and linear observers), the PI baseline and the
second-order ADRC: the cost of a 200 us velocity tick and of a 2 ms position task, each as a
fraction of the 200 us period and against one ``pin.aba`` call, then the real-time factor of a
closed-loop run of the paper's circle (w = 2) on the paper plant.
Run: ``python benchmarks/bench_control.py``.
"""

from __future__ import annotations

import timeit

import numpy as np
import pinocchio as pin

import adrcarm
from adrcarm.experiments import Experiment, run_experiment
from adrcarm.scenario.run import build_run


def best(fn, number, repeat=7):
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main():
    robot = adrcarm.load_robot("jr605")
    ref = build_run(Experiment(controller="adrc", w=2.0).spec())[2]
    y0 = robot.q_home * robot.drives.eta
    Y = y0 + 1e-3 * np.random.default_rng(0).standard_normal((4096, 6))
    m = pin.Model(robot.model)
    d = m.createData()
    q, v, tau = robot.q_home.copy(), np.zeros(6), np.zeros(6)
    t_aba = best(lambda: pin.aba(m, d, q, v, tau), 20000)
    period = 2e-4
    run_experiment(Experiment(controller="pi", w=8.0))  # warm-up: compiled kernels, caches
    print(f"one pin.aba call: {t_aba * 1e6:.2f} us (the plant makes one per substep: 5 per tick elastic, 2 rigid)")
    print(f"{'controller':22s} {'velocity tick':>14s} {'/ period':>9s} {'/ aba':>7s} "
          f"{'position task':>14s} {'/ aba':>7s} {'closed-loop RTF':>16s}")
    for kind in ("adrc", "adrc-leso", "pi", "pi+ff", "adrc2"):
        ctrl = build_run(Experiment(controller=kind, w=2.0).spec())[1]
        ctrl.reset(y0)
        tasks = {tk.name: tk.update for tk in ctrl.tasks()}
        k = [1]

        def fast():
            i = k[0]
            k[0] = i + 1 if i < 4000 else 1
            tasks["velocity" if "velocity" in tasks else "position"](i, i * period, Y[i & 4095])

        t_fast = best(fast, 4000)
        if "velocity" in tasks:
            def slow():
                i = k[0]
                k[0] = i + 10 if i < 3990 else 10
                tasks["position"](i, i * period, Y[i & 4095])
            t_slow = best(slow, 400)
        else:
            t_slow = float("nan")
        run = run_experiment(Experiment(controller=kind, w=2.0))
        rtf = run.result.meta["real_time_factor"]  # the simulation loop alone
        print(f"{kind:22s} {t_fast * 1e6:11.1f} us {t_fast / period:9.3f} {t_fast / t_aba:7.1f} "
              f"{t_slow * 1e6:11.1f} us {t_slow / t_aba:7.1f} {rtf:16.2f}")


if __name__ == "__main__":
    main()
